/* libFuzzer target: the generated CAN codec (fsw_codec.c).
 *
 * Input: a sequence of operations, each a selector byte and its operands.
 *   even selector: a received frame (id, dlc, flags, 8 data bytes; the id is
 *     one of ours with a fuzzed node id, or any 29/11-bit value): classify it
 *     and unpack it as every message;
 *   odd selector: a message to pack from fuzzed values (any float bit
 *     pattern, any 64-bit count) for a fuzzed node id.
 * Invariants: every status is one the API documents; a frame that unpacks
 * (clamped or not) re-packs without clamping and unpacks to the same values;
 * whatever is packed is a complete frame of that message that unpacks
 * without a range error, and packing its values again gives the same bytes. */
#include "fuzz_util.h"
#include "fsw_codec.h"

static int same_values(const fsw_codec_value_t *a, const fsw_codec_value_t *b, unsigned n)
{
    unsigned i;
    for (i = 0u; i < n; ++i) {
        if (a[i].uint != b[i].uint || memcmp(&a[i].real, &b[i].real, sizeof a[i].real) != 0) {
            return 0;
        }
    }
    return 1;
}

static void received_frame(fuzz_reader_t *r)
{
    fsw_can_frame_t f, g;
    fsw_codec_value_t v[FSW_CODEC_MAX_SIGNALS], w[FSW_CODEC_MAX_SIGNALS];
    fsw_can_msg_t msg = FSW_CAN_MSG_COUNT;
    fsw_codec_id_class_t cls;
    const uint8_t how = fuzz_u8(r);
    unsigned m, b;
    memset(&f, 0, sizeof f);
    if (how & 1u) {
        f.id = fsw_codec_id((fsw_can_msg_t)(fuzz_u8(r) % (unsigned)FSW_CAN_MSG_COUNT), (uint8_t)(fuzz_u8(r) & 0x0Fu));
    } else {
        f.id = fuzz_u32(r) & 0x1FFFFFFFu;
    }
    f.dlc = (uint8_t)(fuzz_u8(r) % 16u);
    f.flags = (uint8_t)(fuzz_u8(r) & 0x07u);
    if (how & 2u) {
        f.flags = FSW_CAN_FRAME_EXT;
        f.dlc = FSW_CAN_DLC;
    }
    for (b = 0u; b < 8u; ++b) {
        f.data[b] = fuzz_u8(r);
    }
    cls = fsw_codec_classify(&f, &msg);
    FUZZ_CHECK(cls == FSW_CODEC_ID_KNOWN || cls == FSW_CODEC_ID_UNKNOWN_TYPE || cls == FSW_CODEC_ID_FOREIGN);
    if (cls == FSW_CODEC_ID_KNOWN) {
        FUZZ_CHECK((unsigned)msg < (unsigned)FSW_CAN_MSG_COUNT);
        FUZZ_CHECK(fsw_codec_id(msg, FSW_CAN_NODE_OF(f.id)) == f.id);
    }
    for (m = 0u; m < (unsigned)FSW_CAN_MSG_COUNT; ++m) {
        const unsigned n = fsw_codec_signal_count((fsw_can_msg_t)m);
        const fsw_status_t st = fsw_codec_unpack((fsw_can_msg_t)m, &f, v);
        FUZZ_CHECK(n >= 1u && n <= FSW_CODEC_MAX_SIGNALS);
        FUZZ_CHECK(st == FSW_OK || st == FSW_ERR_RANGE || st == FSW_ERR_INPUT);
        FUZZ_CHECK(st == FSW_ERR_INPUT || (cls == FSW_CODEC_ID_KNOWN && msg == (fsw_can_msg_t)m));
        if (st == FSW_ERR_INPUT) {
            continue;
        }
        /* Decoded values are in range by construction (clamped): re-encoding
         * must not clamp, and must decode to exactly the same values. */
        FUZZ_CHECK(fsw_codec_pack((fsw_can_msg_t)m, v, FSW_CAN_NODE_OF(f.id), &g) == FSW_OK);
        FUZZ_CHECK(g.id == f.id && g.dlc == FSW_CAN_DLC && g.flags == FSW_CAN_FRAME_EXT);
        FUZZ_CHECK(fsw_codec_unpack((fsw_can_msg_t)m, &g, w) == FSW_OK);
        FUZZ_CHECK(same_values(v, w, n));
        if (st == FSW_OK) {
            /* In range: the frame's signal bits come back unchanged. */
            fsw_can_frame_t h;
            FUZZ_CHECK(fsw_codec_pack((fsw_can_msg_t)m, w, FSW_CAN_NODE_OF(f.id), &h) == FSW_OK);
            FUZZ_CHECK(memcmp(h.data, g.data, 8) == 0);
        }
    }
}

static void packed_message(fuzz_reader_t *r)
{
    const fsw_can_msg_t m = (fsw_can_msg_t)(fuzz_u8(r) % (unsigned)FSW_CAN_MSG_COUNT);
    const unsigned n = fsw_codec_signal_count(m);
    const uint8_t node = (uint8_t)(fuzz_u8(r) % 20u);
    fsw_codec_value_t v[FSW_CODEC_MAX_SIGNALS], w[FSW_CODEC_MAX_SIGNALS];
    fsw_can_frame_t f, g;
    fsw_status_t st;
    unsigned i;
    for (i = 0u; i < n; ++i) {
        v[i].real = fuzz_real_bits(r);
        v[i].uint = fuzz_u64(r) >> (fuzz_u8(r) % 64u);   /* small counts as often as huge ones */
    }
    st = fsw_codec_pack(m, v, node, &f);
    if (node > FSW_CAN_NODE_MAX) {
        FUZZ_CHECK(st == FSW_ERR_INPUT);
        return;
    }
    FUZZ_CHECK(st == FSW_OK || st == FSW_ERR_RANGE);
    FUZZ_CHECK(f.id == fsw_codec_id(m, node) && f.dlc == FSW_CAN_DLC && f.flags == FSW_CAN_FRAME_EXT);
    FUZZ_CHECK(fsw_codec_unpack(m, &f, w) == FSW_OK);            /* clamped into range */
    FUZZ_CHECK(fsw_codec_pack(m, w, node, &g) == FSW_OK);
    FUZZ_CHECK(memcmp(f.data, g.data, 8) == 0);
    for (i = 0u; i < n; ++i) {
        FUZZ_CHECK(fuzz_finite(w[i].real));
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_reader_t r = {data, size};
    while (fuzz_left(&r) > 0u) {
        if (fuzz_u8(&r) & 1u) {
            packed_message(&r);
        } else {
            received_frame(&r);
        }
    }
    return 0;
}
