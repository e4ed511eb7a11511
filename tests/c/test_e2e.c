/* test_e2e.c - E2E protection (AUTOSAR Profile 1 style): CRC-8 SAE J1850,
 * protect/check round trip, exhaustive single-bit corruption, wrong data id,
 * and the alive-counter verdicts (repeated, some lost, wrong sequence, wrap). */
#include <stdint.h>
#include <string.h>

#include "../../firmware/protocol/e2e.h"
#include "suites.h"

/* Data ids of the protected frames (the CAN ids, see iwip.dbc). */
#define ID_ENCODER 0x110u
#define ID_MOTOR_STATUS 0x111u
#define ID_MOTOR_CMD 0x120u

/* Independent reference: CRC-8 SAE J1850 over one contiguous buffer, MSB
 * first, poly 0x1D, init 0xFF, final xor 0xFF. */
static uint8_t ref_crc8(const uint8_t *p, size_t n)
{
    unsigned crc = 0xFFu;
    for (size_t i = 0; i < n; i++) {
        for (int b = 7; b >= 0; b--) {
            const unsigned in = ((unsigned)p[i] >> b) & 1u;
            const unsigned top = (crc >> 7) & 1u;
            crc = (crc << 1) & 0xFFu;
            if (top ^ in) {
                crc ^= 0x1Du;
            }
        }
    }
    return (uint8_t)(crc ^ 0xFFu);
}

/* The documented frame CRC: data id (LE) then bytes 0..6. */
static uint8_t ref_frame_crc(const uint8_t frame[8], uint16_t data_id)
{
    uint8_t buf[9];
    buf[0] = (uint8_t)(data_id & 0xFFu);
    buf[1] = (uint8_t)(data_id >> 8);
    memcpy(&buf[2], frame, 7u);
    return ref_crc8(buf, sizeof(buf));
}

/* A deterministic payload in bytes 0..6 (byte 6 low nibble included), then
 * protected with the given counter. */
static void make_frame(uint8_t frame[8], unsigned seed, uint16_t data_id, uint8_t counter)
{
    uint32_t x = 2463534242u ^ (seed * 2654435761u);
    for (int i = 0; i < 8; i++) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        frame[i] = (uint8_t)(x >> 24);
    }
    uint8_t c = counter;
    e2e_protect(frame, data_id, &c);
}

START_TEST(test_crc_check_value)
{
    const uint8_t check[] = "123456789";
    ck_assert_uint_eq(e2e_crc8_j1850(check, 9u, 0x00u), 0x4Bu);
    ck_assert_uint_eq(ref_crc8(check, 9u), 0x4Bu);
    /* crc_in continues a previous result: any split gives the same CRC */
    for (size_t k = 0; k <= 9u; k++) {
        const uint8_t head = e2e_crc8_j1850(check, k, 0x00u);
        ck_assert_uint_eq(e2e_crc8_j1850(check + k, 9u - k, head), 0x4Bu);
    }
    /* init 0xFF and final xor 0xFF cancel on the empty string */
    ck_assert_uint_eq(e2e_crc8_j1850(check, 0u, 0x00u), 0x00u);
}
END_TEST

START_TEST(test_protect_layout)
{
    for (unsigned seed = 0; seed < 64u; seed++) {
        uint8_t frame[8], orig[8];
        make_frame(orig, seed, 0u, 0u); /* just a payload */
        memcpy(frame, orig, sizeof(frame));
        uint8_t counter = (uint8_t)(seed & 0x0Fu);
        e2e_protect(frame, ID_ENCODER, &counter);
        ck_assert_uint_eq(counter, (seed + 1u) & 0x0Fu);
        ck_assert_mem_eq(frame, orig, 6u);                            /* bytes 0..5 untouched */
        ck_assert_uint_eq(frame[6] & 0x0Fu, orig[6] & 0x0Fu);         /* low nibble kept */
        ck_assert_uint_eq(frame[6] >> 4, seed & 0x0Fu);               /* alive counter */
        ck_assert_uint_eq(frame[7], ref_frame_crc(frame, ID_ENCODER)); /* documented CRC */
    }
}
END_TEST

START_TEST(test_protect_then_check_consecutive)
{
    e2e_rx_t rx;
    e2e_rx_init(&rx, 1u);
    uint8_t counter = 5u; /* start anywhere: the first frame is INITIAL */
    for (unsigned k = 0; k < 3u * 16u + 3u; k++) {
        uint8_t frame[8];
        make_frame(frame, 1000u + k, ID_MOTOR_CMD, 0u);
        const uint8_t sent = counter;
        e2e_protect(frame, ID_MOTOR_CMD, &counter);
        ck_assert_uint_eq(counter, (sent + 1u) & 0x0Fu);
        const enum e2e_status st = e2e_check(&rx, frame, ID_MOTOR_CMD);
        ck_assert_int_eq(st, k == 0u ? E2E_INITIAL : E2E_OK);
        ck_assert_uint_eq(rx.last, sent);
        ck_assert_uint_eq(rx.have_last, 1u);
    }
}
END_TEST

START_TEST(test_every_single_bit_flip_is_wrong_crc)
{
    const uint16_t ids[] = {ID_ENCODER, ID_MOTOR_STATUS, ID_MOTOR_CMD};
    for (size_t i = 0; i < sizeof(ids) / sizeof(ids[0]); i++) {
        for (unsigned seed = 0; seed < 16u; seed++) {
            const uint8_t c = (uint8_t)seed; /* every counter value once */
            uint8_t frame[8];
            make_frame(frame, seed, ids[i], c);
            /* receiver has accepted c-1, so the intact frame would be OK */
            e2e_rx_t rx;
            e2e_rx_init(&rx, 1u);
            uint8_t prev[8];
            make_frame(prev, seed + 100u, ids[i], (uint8_t)((c + 15u) & 0x0Fu));
            ck_assert_int_eq(e2e_check(&rx, prev, ids[i]), E2E_INITIAL);
            const e2e_rx_t before = rx;
            for (unsigned bit = 0; bit < 64u; bit++) {
                uint8_t bad[8];
                memcpy(bad, frame, sizeof(bad));
                bad[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
                ck_assert_msg(e2e_check(&rx, bad, ids[i]) == E2E_WRONG_CRC,
                              "id 0x%03x counter %u: flip of bit %u not detected",
                              (unsigned)ids[i], (unsigned)c, bit);
                ck_assert_mem_eq(&rx, &before, sizeof(rx)); /* rejected: no state change */
            }
            ck_assert_int_eq(e2e_check(&rx, frame, ids[i]), E2E_OK);
        }
    }
}
END_TEST

START_TEST(test_other_data_id_is_wrong_crc)
{
    const uint16_t ids[] = {ID_ENCODER, ID_MOTOR_STATUS, ID_MOTOR_CMD};
    const size_t n = sizeof(ids) / sizeof(ids[0]);
    for (size_t i = 0; i < n; i++) {
        for (unsigned seed = 0; seed < 16u; seed++) {
            uint8_t frame[8];
            make_frame(frame, seed, ids[i], (uint8_t)seed);
            /* copied onto another protected frame's id */
            for (size_t j = 0; j < n; j++) {
                e2e_rx_t rx;
                e2e_rx_init(&rx, 1u);
                ck_assert_int_eq(e2e_check(&rx, frame, ids[j]), i == j ? E2E_INITIAL : E2E_WRONG_CRC);
            }
            /* any id one bit away (all 16 bits of the data id are covered) */
            for (unsigned bit = 0; bit < 16u; bit++) {
                e2e_rx_t rx;
                e2e_rx_init(&rx, 1u);
                const uint16_t other = (uint16_t)(ids[i] ^ (1u << bit));
                ck_assert_int_eq(e2e_check(&rx, frame, other), E2E_WRONG_CRC);
                ck_assert_uint_eq(rx.have_last, 0u);
            }
        }
    }
}
END_TEST

START_TEST(test_duplicate_is_repeated_and_keeps_state)
{
    e2e_rx_t rx;
    e2e_rx_init(&rx, 3u);
    uint8_t f0[8], f1[8], f2[8];
    make_frame(f0, 1u, ID_ENCODER, 14u);
    make_frame(f1, 2u, ID_ENCODER, 15u);
    make_frame(f2, 3u, ID_ENCODER, 0u);
    ck_assert_int_eq(e2e_check(&rx, f0, ID_ENCODER), E2E_INITIAL);
    ck_assert_int_eq(e2e_check(&rx, f1, ID_ENCODER), E2E_OK);
    const e2e_rx_t before = rx;
    for (int k = 0; k < 3; k++) {
        ck_assert_int_eq(e2e_check(&rx, f1, ID_ENCODER), E2E_REPEATED);
        ck_assert_mem_eq(&rx, &before, sizeof(rx));
    }
    /* a new frame with another payload but the same counter is REPEATED too */
    uint8_t f1b[8];
    make_frame(f1b, 99u, ID_ENCODER, 15u);
    ck_assert_int_eq(e2e_check(&rx, f1b, ID_ENCODER), E2E_REPEATED);
    ck_assert_mem_eq(&rx, &before, sizeof(rx));
    /* the state did not move: the next counter is a plain OK, not SOME_LOST */
    ck_assert_int_eq(e2e_check(&rx, f2, ID_ENCODER), E2E_OK);
    ck_assert_uint_eq(rx.last, 0u);
}
END_TEST

/* For every max_delta, start counter and step 1..15: the verdict, and whether
 * the state advanced (checked with the frame that follows). */
START_TEST(test_counter_steps)
{
    const uint8_t deltas[] = {1u, 2u, 3u, 5u, 7u, 14u, 15u};
    for (size_t d = 0; d < sizeof(deltas) / sizeof(deltas[0]); d++) {
        const unsigned max_delta = deltas[d];
        for (unsigned start = 0; start < 16u; start++) {
            for (unsigned step = 1; step < 16u; step++) {
                e2e_rx_t rx;
                e2e_rx_init(&rx, (uint8_t)max_delta);
                ck_assert_uint_eq(rx.max_delta, max_delta);
                uint8_t f[8];
                make_frame(f, start, ID_MOTOR_STATUS, (uint8_t)start);
                ck_assert_int_eq(e2e_check(&rx, f, ID_MOTOR_STATUS), E2E_INITIAL);
                const uint8_t c = (uint8_t)((start + step) & 0x0Fu);
                make_frame(f, start + 16u * step, ID_MOTOR_STATUS, c);
                const enum e2e_status st = e2e_check(&rx, f, ID_MOTOR_STATUS);
                enum e2e_status want;
                if (step == 1u) {
                    want = E2E_OK;
                } else if (step <= max_delta) {
                    want = E2E_OK_SOME_LOST;
                } else {
                    want = E2E_WRONG_SEQ;
                }
                ck_assert_msg(st == want, "max_delta %u, %u -> %u: got %d, want %d", max_delta,
                              start, (unsigned)c, (int)st, (int)want);
                /* accepted frames advance the state, WRONG_SEQ does not */
                const unsigned expect_last = (want == E2E_WRONG_SEQ) ? start : c;
                ck_assert_uint_eq(rx.last, expect_last);
                make_frame(f, 7u, ID_MOTOR_STATUS, (uint8_t)((expect_last + 1u) & 0x0Fu));
                ck_assert_int_eq(e2e_check(&rx, f, ID_MOTOR_STATUS), E2E_OK);
            }
        }
    }
}
END_TEST

START_TEST(test_max_delta_zero_means_one)
{
    e2e_rx_t rx;
    e2e_rx_init(&rx, 0u);
    ck_assert_uint_eq(rx.max_delta, 1u);
    uint8_t f[8];
    make_frame(f, 1u, ID_ENCODER, 3u);
    ck_assert_int_eq(e2e_check(&rx, f, ID_ENCODER), E2E_INITIAL);
    make_frame(f, 2u, ID_ENCODER, 5u);
    ck_assert_int_eq(e2e_check(&rx, f, ID_ENCODER), E2E_WRONG_SEQ);
    make_frame(f, 3u, ID_ENCODER, 4u);
    ck_assert_int_eq(e2e_check(&rx, f, ID_ENCODER), E2E_OK);
}
END_TEST

START_TEST(test_counter_wrap_15_to_0)
{
    e2e_rx_t rx;
    e2e_rx_init(&rx, 1u);
    uint8_t counter = 15u, f[8];
    make_frame(f, 1u, ID_ENCODER, 0u);
    e2e_protect(f, ID_ENCODER, &counter);
    ck_assert_uint_eq(counter, 0u); /* the sender wraps too */
    ck_assert_uint_eq(f[6] >> 4, 15u);
    ck_assert_int_eq(e2e_check(&rx, f, ID_ENCODER), E2E_INITIAL);
    make_frame(f, 2u, ID_ENCODER, 0u);
    e2e_protect(f, ID_ENCODER, &counter);
    ck_assert_uint_eq(f[6] >> 4, 0u);
    ck_assert_int_eq(e2e_check(&rx, f, ID_ENCODER), E2E_OK);
    ck_assert_uint_eq(rx.last, 0u);
    /* and 14 -> 0 across the wrap is a loss of one frame */
    e2e_rx_t rx2;
    e2e_rx_init(&rx2, 2u);
    make_frame(f, 3u, ID_ENCODER, 14u);
    ck_assert_int_eq(e2e_check(&rx2, f, ID_ENCODER), E2E_INITIAL);
    make_frame(f, 4u, ID_ENCODER, 0u);
    ck_assert_int_eq(e2e_check(&rx2, f, ID_ENCODER), E2E_OK_SOME_LOST);
}
END_TEST

Suite *e2e_suite(void)
{
    Suite *s = suite_create("e2e");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_crc_check_value);
    tcase_add_test(tc, test_protect_layout);
    tcase_add_test(tc, test_protect_then_check_consecutive);
    tcase_add_test(tc, test_every_single_bit_flip_is_wrong_crc);
    tcase_add_test(tc, test_other_data_id_is_wrong_crc);
    tcase_add_test(tc, test_duplicate_is_repeated_and_keeps_state);
    tcase_add_test(tc, test_counter_steps);
    tcase_add_test(tc, test_max_delta_zero_means_one);
    tcase_add_test(tc, test_counter_wrap_15_to_0);
    suite_add_tcase(s, tc);
    return s;
}
