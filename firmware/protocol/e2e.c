/* e2e.c - CRC-8 SAE J1850 and alive-counter checking. */
#include "e2e.h"

uint8_t e2e_crc8_j1850(const uint8_t *data, size_t len, uint8_t crc_in)
{
    /* crc_in is a previous result (0xFF-xored) or 0x00 to start */
    uint8_t crc = (uint8_t)(crc_in ^ 0xFFu);
    for (size_t i = 0; i < len; i++) {
        crc ^= data[i];
        for (int b = 0; b < 8; b++) {
            crc = (uint8_t)((crc & 0x80u) ? (((unsigned)crc << 1) ^ 0x1Du) : ((unsigned)crc << 1));
        }
    }
    return (uint8_t)(crc ^ 0xFFu);
}

static uint8_t frame_crc(const uint8_t frame[8], uint16_t data_id)
{
    const uint8_t id[2] = {(uint8_t)(data_id & 0xFFu), (uint8_t)(data_id >> 8)};
    return e2e_crc8_j1850(frame, 7u, e2e_crc8_j1850(id, 2u, 0x00u));
}

int e2e_crc_ok(const uint8_t frame[8], uint16_t data_id)
{
    return (frame[E2E_CRC_BYTE] == frame_crc(frame, data_id)) ? 1 : 0;
}

void e2e_protect(uint8_t frame[8], uint16_t data_id, uint8_t *counter)
{
    frame[E2E_ALIVE_BYTE] = (uint8_t)((frame[E2E_ALIVE_BYTE] & 0x0Fu) | ((*counter & 0x0Fu) << 4));
    frame[E2E_CRC_BYTE] = frame_crc(frame, data_id);
    *counter = (uint8_t)((*counter + 1u) & 0x0Fu);
}

void e2e_rx_init(e2e_rx_t *rx, uint8_t max_delta)
{
    rx->last = 0u;
    rx->have_last = 0u;
    rx->max_delta = (max_delta == 0u) ? 1u : max_delta;
}

void e2e_rx_resync(e2e_rx_t *rx, const uint8_t frame[8])
{
    rx->last = (uint8_t)(frame[E2E_ALIVE_BYTE] >> 4);
    rx->have_last = 1u;
}

enum e2e_status e2e_check(e2e_rx_t *rx, const uint8_t frame[8], uint16_t data_id)
{
    if (e2e_crc_ok(frame, data_id) == 0) {
        return E2E_WRONG_CRC;
    }
    const uint8_t c = (uint8_t)(frame[E2E_ALIVE_BYTE] >> 4);
    if (!rx->have_last) {
        rx->last = c;
        rx->have_last = 1u;
        return E2E_INITIAL;
    }
    const uint8_t delta = (uint8_t)((c - rx->last) & 0x0Fu);
    if (delta == 0u) {
        return E2E_REPEATED;
    }
    if (delta > rx->max_delta) {
        return E2E_WRONG_SEQ;
    }
    rx->last = c;
    return (delta == 1u) ? E2E_OK : E2E_OK_SOME_LOST;
}
