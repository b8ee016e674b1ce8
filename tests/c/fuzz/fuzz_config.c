/* libFuzzer target: the node program's config file parser
 * (fsw/app/config_file.c) and fsw_cycle_config_set / fsw_cycle_init behind it.
 *
 * Input: byte 0 the node id given on the command line (0..255: 1..254 are
 * valid, FSW_CYCLE_NODE_MAX), the rest the file's text, read through fmemopen.
 * Invariants: the parser returns 0 or -1; on -1 the message is a non-empty,
 * terminated string naming the file; on 0 every key is within its range
 * (m_max_Am2 within the torquer's hard limit), node_id is the given one, and
 * fsw_cycle_init either accepts the config or refuses it with FSW_ERR_CONFIG. */
#include "fuzz_util.h"
#include "config_file.h"
#include "fsw_hw.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static fsw_cycle_config_t cfg;
    static fsw_cycle_state_t s;
    char err[512];
    unsigned node_id;
    FILE *fp;
    int rc;
    if (size < 2u) {
        return 0;   /* fmemopen needs a buffer */
    }
    node_id = data[0] % (FSW_CYCLE_NODE_MAX + 2u);
    fp = fmemopen((void *)(uintptr_t)(data + 1), size - 1u, "r");
    FUZZ_CHECK(fp != NULL);
    memset(err, 'x', sizeof err);
    rc = fsw_app_read_config(fp, "fuzz.cfg", node_id, &cfg, err, sizeof err);
    fclose(fp);
    FUZZ_CHECK(rc == 0 || rc == -1);
    if (rc != 0) {
        FUZZ_CHECK(memchr(err, '\0', sizeof err) != NULL && err[0] != '\0');
        FUZZ_CHECK(node_id < 1u || node_id > FSW_CYCLE_NODE_MAX || strncmp(err, "fuzz.cfg", 8) == 0);
        return 0;
    }
    FUZZ_CHECK(node_id >= 1u && node_id <= FSW_CYCLE_NODE_MAX);
    FUZZ_CHECK(cfg.node_id == node_id);
    FUZZ_CHECK(cfg.m_max_Am2 > FSW_C(0.0) && cfg.m_max_Am2 <= FSW_HW_TORQUER_MAX_AM2);
    {
        uint32_t i;
        const char *key;
        for (i = 0u; (key = fsw_cycle_config_key(i)) != NULL; ++i) {
            fsw_real_t v, lo, hi;
            FUZZ_CHECK(fsw_cycle_config_get(&cfg, key, &v) == FSW_OK);
            FUZZ_CHECK(fsw_cycle_config_range(key, &lo, &hi) == FSW_OK);
            FUZZ_CHECK(v >= lo && v <= hi);
        }
    }
    rc = fsw_cycle_init(&s, &cfg);
    FUZZ_CHECK(rc == FSW_OK || rc == FSW_ERR_CONFIG);
    return 0;
}
