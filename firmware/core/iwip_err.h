/* iwip_err.h - error codes shared by the core, the app and the ports.
 *
 * littlefs/Zephyr convention: 0 is success, errors are negative, and every
 * function that can fail documents which of these it returns. */
#ifndef IWIP_ERR_H
#define IWIP_ERR_H

enum iwip_err {
    IWIP_OK      = 0,
    IWIP_EINVAL  = -22,  /* a configuration value is out of range or non-finite */
    IWIP_ERANGE  = -34,  /* a value cannot be represented (e.g. fixed-point format) */
    IWIP_EIO     = -5,   /* transport or device error (ports) */
    IWIP_EAGAIN  = -11,  /* nothing available now; try again (ports, never blocks) */
    IWIP_EBADMSG = -74,  /* a frame failed its length, counter or CRC check */
    IWIP_ENOSYS  = -38   /* an optional operation the port does not have (hal/can_port.h) */
};

#endif /* IWIP_ERR_H */
