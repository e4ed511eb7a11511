/* e2e.h - end-to-end protection of safety-relevant frames, AUTOSAR E2E
 * Profile 1 style: a 4-bit alive counter and a CRC-8 SAE J1850.
 *
 * Frame layout used by SIM_Encoder, SIM_MotorStatus and FW_MotorCmd (see
 * iwip.dbc): byte 6 bits 4..7 = alive counter (0..15, wraps), byte 7 = CRC.
 * The CRC (poly 0x1D, init 0xFF, final xor 0xFF; check value 0x4B over
 * "123456789") covers the 16-bit data id (the CAN id, little-endian) and
 * bytes 0..6, so a frame copied to another id fails the check. */
#ifndef E2E_H
#define E2E_H

#include <stddef.h>
#include <stdint.h>

#define E2E_ALIVE_BYTE 6u
#define E2E_CRC_BYTE 7u

/* Receive-side verdicts, one per frame (AUTOSAR P01 names in brackets). */
enum e2e_status {
    E2E_OK = 0,          /* counter = last + 1 [OK] */
    E2E_INITIAL = 1,     /* first valid frame after reset [INITIAL] */
    E2E_OK_SOME_LOST = 2,/* counter jumped by 2..max_delta: frames lost [OKSOMELOST] */
    E2E_REPEATED = 3,    /* same counter again: duplicate or stale [REPEATED] */
    E2E_WRONG_SEQ = 4,   /* jumped by more than max_delta (or went back) [WRONGSEQUENCE] */
    E2E_WRONG_CRC = 5    /* CRC mismatch: corrupted or wrong id [WRONGCRC] */
};

typedef struct {
    uint8_t last;        /* last accepted counter */
    uint8_t have_last;   /* 0 until the first accepted frame */
    uint8_t max_delta;   /* largest counter step still accepted (>= 1) */
} e2e_rx_t;

uint8_t e2e_crc8_j1850(const uint8_t *data, size_t len, uint8_t crc_in);

/* Write counter into byte 6 (high nibble) and the CRC into byte 7 of an
 * 8-byte frame; *counter advances modulo 16. */
void e2e_protect(uint8_t frame[8], uint16_t data_id, uint8_t *counter);

void e2e_rx_init(e2e_rx_t *rx, uint8_t max_delta);
/* 1 if byte 7 is the CRC of the data id and bytes 0..6 (no counter state). */
int e2e_crc_ok(const uint8_t frame[8], uint16_t data_id);

/* Check an 8-byte frame. Updates the counter state only for accepted frames
 * (E2E_OK, E2E_INITIAL, E2E_OK_SOME_LOST). Returns the verdict. */
enum e2e_status e2e_check(e2e_rx_t *rx, const uint8_t frame[8], uint16_t data_id);
/* After E2E_WRONG_SEQ: take the refused frame's counter as the reference
 * (the frame itself stays refused), so that the next frame is OK only if it
 * follows that one; a sender with counters out of order keeps failing
 * instead of restarting as INITIAL on every frame. */
void e2e_rx_resync(e2e_rx_t *rx, const uint8_t frame[8]);

#endif /* E2E_H */
