/* crc32.c - CRC-32 (IEEE 802.3), bitwise. */
#include "crc32.h"

uint32_t crc32_update(uint32_t crc, const uint8_t *data, size_t n)
{
    uint32_t c = crc;
    for (size_t i = 0u; i < n; i++) {
        c ^= (uint32_t)data[i];
        for (unsigned b = 0u; b < 8u; b++) {
            const uint32_t mask = (uint32_t)0u - (c & 1u);
            c = (c >> 1) ^ (0xEDB88320u & mask);
        }
    }
    return c;
}

uint32_t crc32_update_u32(uint32_t crc, uint32_t v)
{
    const uint8_t b[4] = {(uint8_t)(v & 0xFFu), (uint8_t)((v >> 8) & 0xFFu),
                          (uint8_t)((v >> 16) & 0xFFu), (uint8_t)((v >> 24) & 0xFFu)};
    return crc32_update(crc, b, sizeof b);
}
