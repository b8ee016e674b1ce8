/* Parameter tables: how a module names its tunable config members.
 *
 * Each module with keys exports a table of fsw_param_t, each row a key name,
 * the member's offset in that module's own config struct, its type and its
 * accepted range. The cycle joins the tables (fsw_cycle.h, fsw_cycle_config.c)
 * and places each at the offset of the module's config in fsw_cycle_config_t,
 * so the key names and ranges live next to the struct they describe. */
#ifndef FSW_PARAM_H
#define FSW_PARAM_H

#include <stddef.h>
#include "fsw_types.h"

/* FSW_PARAM_PERIOD: seconds that must be a whole number of milliseconds (the
 * control period: k periods must be exact in integer mission time). */
typedef enum {
    FSW_PARAM_REAL = 0,
    FSW_PARAM_PERIOD = 1,
    FSW_PARAM_U8 = 2,
    FSW_PARAM_U16 = 3,
    FSW_PARAM_U32 = 4
} fsw_param_type_t;

typedef struct {
    const char *key;
    uint8_t type;              /* fsw_param_type_t */
    size_t offset;             /* in the owning module's config struct */
    fsw_real_t lo, hi;         /* accepted range, inclusive */
} fsw_param_t;

/* A module's table: rows and their count. */
typedef struct {
    const fsw_param_t *rows;
    uint32_t n;
} fsw_param_table_t;

/* Rows of a table, written with the owning struct and member. */
#define FSW_PARAM(name, type, st, member, lo, hi) { name, (uint8_t)(type), offsetof(st, member), lo, hi }
#define FSW_PARAM_R(name, st, member, lo, hi) FSW_PARAM(name, FSW_PARAM_REAL, st, member, FSW_C(lo), FSW_C(hi))
#define FSW_PARAM_P(name, st, member, lo, hi) FSW_PARAM(name, FSW_PARAM_PERIOD, st, member, FSW_C(lo), FSW_C(hi))
#define FSW_PARAM_U8(name, st, member, lo, hi) FSW_PARAM(name, FSW_PARAM_U8, st, member, FSW_C(lo), FSW_C(hi))
#define FSW_PARAM_U16(name, st, member, lo, hi) FSW_PARAM(name, FSW_PARAM_U16, st, member, FSW_C(lo), FSW_C(hi))
#define FSW_PARAM_U32(name, st, member, lo, hi) FSW_PARAM(name, FSW_PARAM_U32, st, member, FSW_C(lo), FSW_C(hi))
#define FSW_PARAM_TABLE(rows) { rows, (uint32_t)(sizeof(rows) / sizeof(rows[0])) }

/** @brief Exact, case-sensitive key match (no libc: the flight build has none).
 * @param[in] a  NUL-terminated key, caller-owned; NULL gives false.
 * @param[in] b  NUL-terminated key, caller-owned; NULL gives false.
 * @return true when both are non-NULL and equal character for character. */
bool fsw_param_key_eq(const char *a, const char *b);
/** @brief Why value cannot be written to p, as a fixed sentence ("outside the key's
 * range", "not an integer", ...), or NULL when it can.
 * @param[in] p      the key's row; NULL gives "unknown key".
 * @param[in] value  the candidate value, in the key's unit.
 * @return NULL when value is finite, within [p->lo, p->hi], a whole number of
 *         milliseconds for FSW_PARAM_PERIOD and an integer for the integer types;
 *         otherwise a static string (never freed) saying which test failed. */
const char *fsw_param_error(const fsw_param_t *p, fsw_real_t value);
/** @brief Writes value into the member of p in the struct at base: FSW_ERR_CONFIG
 * (nothing written) when fsw_param_error would refuse it, FSW_ERR_NULL.
 * @param[in]     p      the key's row, not NULL.
 * @param[in,out] base   the owning module's config struct (the one p->offset is
 *                       in), caller-owned; only the member is written.
 * @param[in]     value  the value in the key's unit, accepted by fsw_param_error.
 * @return FSW_OK; FSW_ERR_CONFIG (nothing written) when fsw_param_error refuses
 *         value or p->type is unknown; FSW_ERR_NULL when p or base is NULL. */
fsw_status_t fsw_param_write(const fsw_param_t *p, void *base, fsw_real_t value);
/** @brief Reads the member of p from the struct at base as fsw_real_t.
 * @param[in]  p      the key's row, not NULL.
 * @param[in]  base   the owning module's config struct, caller-owned, not NULL.
 * @param[out] value  the member converted to fsw_real_t; caller-owned.
 * @return FSW_OK; FSW_ERR_CONFIG (nothing written) for an unknown p->type;
 *         FSW_ERR_NULL when a pointer is NULL. */
fsw_status_t fsw_param_read(const fsw_param_t *p, const void *base, fsw_real_t *value);

#endif /* FSW_PARAM_H */
