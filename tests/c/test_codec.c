/* CAN codec (fsw_codec.c) in C: known bit patterns, round-half-even ties,
 * clamping of out-of-range, NaN and infinite values, decoding of the unused
 * most negative raw value, frame shape checks. The byte-for-byte comparison
 * against cantools on random values is tests/py/test_can_codec.py; this file
 * runs the same code in the float, double and ASan/UBSan builds. */
#include "fsw_test.h"
#include <string.h>
#include "fsw_codec.h"

static int16_t s16(const fsw_can_frame_t *f, unsigned byte)
{
    return (int16_t)(uint16_t)(f->data[byte] | (f->data[byte + 1u] << 8));
}

static void test_mag_known_bits(void **st)
{
    fsw_can_mag_t m = {FSW_C(2.5e-6), FSW_C(-2.5e-9), FSW_C(0.0), 1u, 0xA5u}, back;
    fsw_can_frame_t f;
    (void)st;
    assert_int_equal(fsw_codec_pack_mag(&m, 2u, &f), FSW_OK);
    assert_int_equal(f.id, FSW_CAN_ID_MAG | 2u);
    assert_int_equal(f.dlc, 8);
    assert_int_equal(f.flags, FSW_CAN_FRAME_EXT);
    assert_int_equal(s16(&f, 0), 1000);       /* 2.5 uT / 2.5 nT */
    assert_int_equal(s16(&f, 2), -1);
    assert_int_equal(s16(&f, 4), 0);
    assert_int_equal(f.data[6], 1);
    assert_int_equal(f.data[7], 0xA5);
    assert_int_equal(fsw_codec_unpack_mag(&f, &back), FSW_OK);
    assert_close(back.b_x_T, 2.5e-6, 2.5e-6 * 4.0 * FSW_TEST_EPS);
    assert_close(back.b_y_T, -2.5e-9, 2.5e-9 * 4.0 * FSW_TEST_EPS);
    assert_int_equal(back.status, 1);
    assert_int_equal(back.counter, 0xA5);
}

/* 21-bit fields straddle byte boundaries: pack three known raw values and read the bits back. */
static void test_gnss_pos_21_bit_fields(void **st)
{
    fsw_can_gnss_pos_t p = {FSW_C(8.0) * FSW_C(1048575.0), FSW_C(-8.0), FSW_C(8.0) * FSW_C(-1048575.0)}, back;
    fsw_can_frame_t f;
    uint64_t w = 0u;
    unsigned i;
    (void)st;
    assert_int_equal(fsw_codec_pack_gnss_pos(&p, 1u, &f), FSW_OK);
    for (i = 8u; i-- > 0u;) {
        w = (w << 8) | f.data[i];
    }
    assert_int_equal(w & 0x1FFFFFu, 0x0FFFFFu);              /* +1048575 */
    assert_int_equal((w >> 21) & 0x1FFFFFu, 0x1FFFFFu);      /* -1 */
    assert_int_equal((w >> 42) & 0x1FFFFFu, 0x100001u);      /* -1048575 */
    assert_int_equal(w >> 63, 0u);                            /* the spare bit stays 0 */
    assert_int_equal(fsw_codec_unpack_gnss_pos(&f, &back), FSW_OK);
    assert_close(back.r_x_m, 8388600.0, 0.0);
    assert_close(back.r_y_m, -8.0, 0.0);
    assert_close(back.r_z_m, -8388600.0, 0.0);
}

static void test_ties_round_half_to_even(void **st)
{
    /* 2^-16 LSB: k/2 LSB is exact in float and double, so these are true ties. */
    static const double halves[] = {0.5, 1.5, 2.5, 3.5, -0.5, -1.5, -2.5, 32766.5};
    static const int16_t want[] = {0, 2, 2, 4, 0, -2, -2, 32766};
    const fsw_real_t lsb = FSW_C(1.52587890625e-05);
    unsigned i;
    (void)st;
    for (i = 0u; i < sizeof(want) / sizeof(want[0]); ++i) {
        fsw_can_dipole_t d = {(fsw_real_t)halves[i] * lsb, FSW_C(0.0), FSW_C(0.0), 0u};
        fsw_can_frame_t f;
        assert_int_equal(fsw_codec_pack_dipole(&d, 1u, &f), FSW_OK);
        assert_int_equal(s16(&f, 0), want[i]);
    }
}

static void test_out_of_range_clamps_and_reports(void **st)
{
    fsw_can_dipole_t d = {FSW_C(1.0), FSW_C(-1.0), (fsw_real_t)test_nan(), 65535u};
    fsw_can_frame_t f;
    fsw_can_tlm_status_t t = {0u, 9u, 0u, 0u, FSW_C(-0.1), (fsw_real_t)test_inf()};
    fsw_can_tick_t k = {0xFFFFFFFFu, UINT64_C(1) << 40};
    (void)st;
    assert_int_equal(fsw_codec_pack_dipole(&d, 1u, &f), FSW_ERR_RANGE);
    assert_int_equal(s16(&f, 0), 32767);
    assert_int_equal(s16(&f, 2), -32767);      /* symmetric: -32768 is never sent */
    assert_int_equal(s16(&f, 4), 0);           /* NaN -> the value nearest 0 */
    assert_int_equal(f.data[6] | (f.data[7] << 8), 65535);
    assert_int_equal(f.dlc, 8);                /* the frame is complete */
    assert_int_equal(fsw_codec_pack_tlm_status(&t, 1u, &f), FSW_ERR_RANGE);
    assert_int_equal(f.data[1] & 0x03u, 3u);   /* mode 9 -> 3, the last defined */
    assert_int_equal(f.data[4] | (f.data[5] << 8), 0);
    assert_int_equal(f.data[6] | (f.data[7] << 8), 65535);
    /* counter beyond 24 bits and t_ms = 2^40 ms, one past the end: both clamp */
    assert_int_equal(fsw_codec_pack_tick(&k, 0u, &f), FSW_ERR_RANGE);
    {
        unsigned b;
        for (b = 0u; b < 8u; ++b) {
            assert_int_equal(f.data[b], 0xFF);
        }
    }
    /* within half an LSB of the end is in range: quantisation, not an error */
    d.m_x_Am2 = FSW_C(0.4999847412109375) + FSW_C(0.25) * FSW_C(1.52587890625e-05);
    d.m_y_Am2 = FSW_C(0.0);
    d.m_z_Am2 = FSW_C(0.0);
    assert_int_equal(fsw_codec_pack_dipole(&d, 1u, &f), FSW_OK);
    assert_int_equal(s16(&f, 0), 32767);
    /* -0.4 LSB of an unsigned signal rounds to 0: fine; -0.6 LSB is below the range */
    t.mode = 0u;
    t.alpha_req_rad = FSW_C(-0.4) * FSW_C(3.0517578125e-05);
    t.alpha_est_rad = FSW_C(0.0);
    assert_int_equal(fsw_codec_pack_tlm_status(&t, 1u, &f), FSW_OK);
    t.alpha_req_rad = FSW_C(-0.6) * FSW_C(3.0517578125e-05);
    assert_int_equal(fsw_codec_pack_tlm_status(&t, 1u, &f), FSW_ERR_RANGE);
}

/* The TICK carries the flight code's whole time representation, bit exact:
 * the last representable ms, the 24-bit counter's last value. */
static void test_tick_carries_integer_time(void **st)
{
    static const uint64_t times[] = {0u, 1u, UINT64_C(4294967295), UINT64_C(4294967296),
                                     UINT64_C(315576000000) + 7u, FSW_TIME_MS_MAX};
    fsw_can_tick_t k, back;
    fsw_can_frame_t f;
    unsigned i;
    (void)st;
    assert_true(FSW_CAN_TICK_T_MS_MAX == FSW_TIME_MS_MAX);   /* one representation, wire and code */
    for (i = 0u; i < sizeof(times) / sizeof(times[0]); ++i) {
        k.counter = FSW_CAN_TICK_COUNTER_MAX - i;
        k.t_ms = times[i];
        assert_int_equal(fsw_codec_pack_tick(&k, 0u, &f), FSW_OK);
        assert_int_equal(fsw_codec_unpack_tick(&f, &back), FSW_OK);
        assert_true(back.t_ms == times[i]);
        assert_int_equal(back.counter, k.counter);
    }
}

static void test_unpack_most_negative_raw_is_out_of_range(void **st)
{
    fsw_can_frame_t f;
    fsw_can_att_q_t q;
    (void)st;
    memset(&f, 0, sizeof(f));
    f.id = FSW_CAN_ID_ATT_Q | 1u;
    f.dlc = 8u;
    f.flags = FSW_CAN_FRAME_EXT;
    f.data[7] = 0x80u;                          /* q_w raw = -32768 */
    f.data[6] = 0x00u;
    f.data[0] = 0xFFu;                          /* q_x raw = 0x7FFF = +32767: the edge, fine */
    f.data[1] = 0x7Fu;
    assert_int_equal(fsw_codec_unpack_att_q(&f, &q), FSW_ERR_RANGE);
    assert_close(q.q_w, -1.0, 4.0 * FSW_TEST_EPS);    /* clamped to the range */
    assert_close(q.q_x, 1.0, 4.0 * FSW_TEST_EPS);
}

static void test_shape_checks(void **st)
{
    fsw_can_mag_t m;
    fsw_can_frame_t f;
    fsw_codec_value_t v[FSW_CODEC_MAX_SIGNALS];
    fsw_can_msg_t msg = FSW_CAN_MSG_COUNT;
    (void)st;
    memset(&f, 0, sizeof(f));
    f.id = FSW_CAN_ID_MAG | 1u;
    f.dlc = 8u;
    f.flags = FSW_CAN_FRAME_EXT;
    assert_int_equal(fsw_codec_unpack_mag(&f, &m), FSW_OK);
    f.dlc = 7u;
    assert_int_equal(fsw_codec_unpack_mag(&f, &m), FSW_ERR_INPUT);
    f.dlc = 8u;
    f.flags = 0u;
    assert_int_equal(fsw_codec_unpack_mag(&f, &m), FSW_ERR_INPUT);
    f.flags = FSW_CAN_FRAME_EXT | FSW_CAN_FRAME_RTR;
    assert_int_equal(fsw_codec_unpack_mag(&f, &m), FSW_ERR_INPUT);
    f.flags = FSW_CAN_FRAME_EXT;
    f.id = FSW_CAN_ID_GNSS_POS | 1u;
    assert_int_equal(fsw_codec_unpack_mag(&f, &m), FSW_ERR_INPUT);
    assert_int_equal(fsw_codec_unpack_mag(NULL, &m), FSW_ERR_NULL);
    assert_int_equal(fsw_codec_unpack_mag(&f, NULL), FSW_ERR_NULL);
    assert_int_equal(fsw_codec_pack_mag(NULL, 1u, &f), FSW_ERR_NULL);
    memset(v, 0, sizeof(v));
    assert_int_equal(fsw_codec_pack(FSW_CAN_MSG_MAG, v, 255u, &f), FSW_ERR_INPUT);
    assert_int_equal(fsw_codec_pack(FSW_CAN_MSG_COUNT, v, 1u, &f), FSW_ERR_INPUT);
    assert_int_equal(fsw_codec_id(FSW_CAN_MSG_TICK, 0u), FSW_CAN_ID_TICK);
    assert_int_equal(fsw_codec_id(FSW_CAN_MSG_TICK, 255u), 0u);
    f.id = FSW_CAN_ID_TLM_RATE | 7u;   /* the failed pack above zeroed f */
    f.flags = FSW_CAN_FRAME_EXT;
    f.dlc = 8u;
    assert_int_equal(fsw_codec_classify(&f, &msg), FSW_CODEC_ID_KNOWN);
    assert_int_equal(msg, FSW_CAN_MSG_TLM_RATE);
    f.id = FSW_CAN_ID_BLOCK | (0x7Fu << FSW_CAN_ID_TYPE_SHIFT) | 1u;   /* no message has type 0x7F */
    assert_int_equal(fsw_codec_classify(&f, &msg), FSW_CODEC_ID_UNKNOWN_TYPE);
    f.flags = 0u;
    assert_int_equal(fsw_codec_classify(&f, &msg), FSW_CODEC_ID_FOREIGN);
    assert_int_equal(fsw_codec_real_bytes(), sizeof(fsw_real_t));
}

/* Every message: random raw words decode (in range or clamped) and re-encode
 * to the same used bits when in range. Exercises every shift under UBSan. */
static void test_all_messages_random_words(void **st)
{
    test_rng_t r = test_rng(99u);
    unsigned msg, i, k;
    (void)st;
    for (msg = 0u; msg < (unsigned)FSW_CAN_MSG_COUNT; ++msg) {
        for (k = 0u; k < 2000u; ++k) {
            fsw_can_frame_t f, g;
            fsw_codec_value_t v[FSW_CODEC_MAX_SIGNALS];
            fsw_status_t s1, s2;
            uint64_t w = test_rng_u64(&r);
            memset(&f, 0, sizeof(f));
            f.id = fsw_codec_id((fsw_can_msg_t)msg, 3u);
            f.dlc = 8u;
            f.flags = FSW_CAN_FRAME_EXT;
            for (i = 0u; i < 8u; ++i) {
                f.data[i] = (uint8_t)(w >> (8u * i));
            }
            s1 = fsw_codec_unpack((fsw_can_msg_t)msg, &f, v);
            assert_true(s1 == FSW_OK || s1 == FSW_ERR_RANGE);
            s2 = fsw_codec_pack((fsw_can_msg_t)msg, v, 3u, &g);
            assert_int_equal(s2, FSW_OK);        /* a decoded (clamped) value is always encodable */
            if (s1 == FSW_OK) {
                fsw_codec_value_t v2[FSW_CODEC_MAX_SIGNALS];
                assert_int_equal(fsw_codec_unpack((fsw_can_msg_t)msg, &g, v2), FSW_OK);
                for (i = 0u; i < fsw_codec_signal_count((fsw_can_msg_t)msg); ++i) {
                    assert_int_equal(v2[i].uint, v[i].uint);
                    assert_true(v2[i].real == v[i].real);
                }
            }
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mag_known_bits),
        cmocka_unit_test(test_gnss_pos_21_bit_fields),
        cmocka_unit_test(test_ties_round_half_to_even),
        cmocka_unit_test(test_out_of_range_clamps_and_reports),
        cmocka_unit_test(test_tick_carries_integer_time),
        cmocka_unit_test(test_unpack_most_negative_raw_is_out_of_range),
        cmocka_unit_test(test_shape_checks),
        cmocka_unit_test(test_all_messages_random_words),
    };
    return cmocka_run_group_tests_name("codec (" FSW_TEST_VARIANT ")", tests, NULL, NULL);
}
