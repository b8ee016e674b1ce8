/* `key = value` config files for fsw_node (config_file.h). */
#include "config_file.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LINE_MAX_CHARS 512
#define KEY_MAX_CHARS 64
#define KEYS_MAX 512

static char *trim(char *s)
{
    char *e;
    while (*s != '\0' && isspace((unsigned char)*s)) {
        s++;
    }
    e = s + strlen(s);
    while (e > s && isspace((unsigned char)e[-1])) {
        *--e = '\0';
    }
    return s;
}

/* A double beyond fsw_real_t's range has no value in the flight code (the
 * conversion would be undefined in the float build): out of every key's range. */
static int fits_real(double v)
{
#ifdef FSW_REAL_DOUBLE
    return isfinite(v);
#else
    return isfinite(v) && fabs(v) <= (double)FLT_MAX;
#endif
}

static int valid_key(const char *k)
{
    size_t i;
    if (k[0] == '\0' || strlen(k) >= KEY_MAX_CHARS) {
        return 0;
    }
    for (i = 0; k[i] != '\0'; ++i) {
        if (!(isalnum((unsigned char)k[i]) || k[i] == '_')) {
            return 0;
        }
    }
    return 1;
}

static int defaults(unsigned node_id, fsw_cycle_config_t *cfg, char *err, size_t errlen)
{
    if (node_id > 0xFFu || fsw_cycle_config_default(cfg, (uint8_t)node_id) != FSW_OK) {
        (void)fsw_cycle_config_default(cfg, 1u);
        snprintf(err, errlen, "node id %u: the flight cycle supports node ids 1..%u", node_id, (unsigned)FSW_CYCLE_NODE_MAX);
        return -1;
    }
    return 0;
}

int fsw_app_read_config(FILE *fp, const char *path, unsigned node_id, fsw_cycle_config_t *cfg, char *err,
                        size_t errlen)
{
    char seen[KEYS_MAX][KEY_MAX_CHARS];
    unsigned seen_line[KEYS_MAX];
    unsigned n_seen = 0;
    char line[LINE_MAX_CHARS + 2];
    unsigned lineno = 0;

    if (defaults(node_id, cfg, err, errlen) != 0) {
        return -1;
    }
    while (fgets(line, sizeof(line), fp) != NULL) {
        char *s, *eq, *key, *val, *end, *hash;
        double v;
        unsigned i;
        lineno++;
        if (strchr(line, '\n') == NULL && !feof(fp)) {
            snprintf(err, errlen, "%s:%u: line longer than %d characters", path, lineno, LINE_MAX_CHARS);
            return -1;
        }
        hash = strchr(line, '#');
        if (hash != NULL) {
            *hash = '\0';
        }
        s = trim(line);
        if (*s == '\0') {
            continue;
        }
        eq = strchr(s, '=');
        if (eq == NULL) {
            snprintf(err, errlen, "%s:%u: expected 'key = value', got '%s'", path, lineno, s);
            return -1;
        }
        *eq = '\0';
        key = trim(s);
        val = trim(eq + 1);
        if (!valid_key(key)) {
            snprintf(err, errlen, "%s:%u: bad key '%s' (letters, digits and _, at most %d characters)", path,
                     lineno, key, KEY_MAX_CHARS - 1);
            return -1;
        }
        errno = 0;
        v = strtod(val, &end);
        if (*val == '\0' || *end != '\0' || errno == ERANGE || !isfinite(v)) {
            snprintf(err, errlen, "%s:%u: key '%s': value '%s' is not a finite decimal number", path, lineno, key,
                     val);
            return -1;
        }
        for (i = 0; i < n_seen; ++i) {
            if (strcmp(seen[i], key) == 0) {
                snprintf(err, errlen, "%s:%u: key '%s' already set on line %u", path, lineno, key, seen_line[i]);
                return -1;
            }
        }
        if (n_seen < KEYS_MAX) {
            memcpy(seen[n_seen], key, strlen(key) + 1);
            seen_line[n_seen] = lineno;
            n_seen++;
        }
        if (strcmp(key, "node_id") == 0 && v != (double)node_id) {
            snprintf(err, errlen, "%s:%u: node_id = %s contradicts --node %u", path, lineno, val, node_id);
            return -1;
        }
        if (!fits_real(v) || fsw_cycle_config_set(cfg, key, (fsw_real_t)v) != FSW_OK) {
            fsw_real_t lo, hi;
            const char *why = fits_real(v) ? fsw_cycle_config_error(key, (fsw_real_t)v) : "outside the key's range";
            if (fsw_cycle_config_range(key, &lo, &hi) == FSW_OK) {
                snprintf(err, errlen, "%s:%u: '%s = %s' rejected: %s (accepted: %g .. %g)", path, lineno, key,
                         val, why != NULL ? why : "refused", (double)lo, (double)hi);
            } else {
                snprintf(err, errlen, "%s:%u: '%s = %s' rejected: %s", path, lineno, key, val,
                         why != NULL ? why : "refused");
            }
            return -1;
        }
    }
    if (ferror(fp)) {
        snprintf(err, errlen, "%s: read error: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

int fsw_app_load_config(const char *path, unsigned node_id, fsw_cycle_config_t *cfg, char *err, size_t errlen)
{
    FILE *fp;
    int rc;
    if (defaults(node_id, cfg, err, errlen) != 0) {
        return -1;
    }
    fp = fopen(path, "r");
    if (fp == NULL) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return -1;
    }
    rc = fsw_app_read_config(fp, path, node_id, cfg, err, errlen);
    fclose(fp);
    return rc;
}
