/* The node's --config file: `key = value` lines applied with fsw_cycle_config_set. */
#ifndef FSW_APP_CONFIG_FILE_H
#define FSW_APP_CONFIG_FILE_H

#include <stddef.h>
#include <stdio.h>

#include "fsw_cycle.h"

/* Starts from fsw_cycle_config_default(node_id), then applies every line of
 * path in order. Syntax: `key = value`, one per line; `#` starts a comment;
 * blank lines are ignored; value is a decimal number (strtod, e.g. 1e-4).
 * Every error names the file and line: unknown key or bad value (as
 * fsw_cycle_config_set decides), malformed line, a key given twice, a
 * node_id that contradicts node_id, an unreadable file.
 * 0 on success; -1 with the message in err. */
int fsw_app_load_config(const char *path, unsigned node_id, fsw_cycle_config_t *cfg, char *err, size_t errlen);

/* The same on an open stream (not closed here); path only names it in the
 * messages. The parser's seam for tests and the fuzzer (tests/c/fuzz). */
int fsw_app_read_config(FILE *fp, const char *path, unsigned node_id, fsw_cycle_config_t *cfg, char *err,
                        size_t errlen);

#endif /* FSW_APP_CONFIG_FILE_H */
