/* crc32.h - CRC-32 (IEEE 802.3, reflected, poly 0xEDB88320: zlib's crc32),
 * bitwise: small, no table, constant time per byte.
 *
 *   crc = crc32_update(0xFFFFFFFFu, data, n) ... ; value = crc ^ 0xFFFFFFFFu
 * equals zlib.crc32(data) (the tests check it against Python's zlib). */
#ifndef CRC32_H
#define CRC32_H

#include <stddef.h>
#include <stdint.h>

uint32_t crc32_update(uint32_t crc, const uint8_t *data, size_t n);

/* The 4 bytes of v, least significant first. */
uint32_t crc32_update_u32(uint32_t crc, uint32_t v);

#endif /* CRC32_H */
