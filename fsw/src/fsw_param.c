/* Parameter tables (fsw_param.h). */
#include "fsw_param.h"
#include "fsw_libm.h"
#include "fsw_time.h"

bool fsw_param_key_eq(const char *a, const char *b)
{
    if (a == 0 || b == 0) {
        return false;
    }
    while (*a != '\0' && *a == *b) {
        ++a;
        ++b;
    }
    return *a == *b;
}

const char *fsw_param_error(const fsw_param_t *p, fsw_real_t value)
{
    uint32_t ms;
    if (p == 0) {
        return "unknown key";
    }
    if (!fsw_isfinite(value)) {
        return "not a finite number";
    }
    if (!(value >= p->lo && value <= p->hi)) {
        return "outside the key's range";
    }
    if (p->type == (uint8_t)FSW_PARAM_PERIOD && fsw_time_ms_of_s_exact(value, &ms) != FSW_OK) {
        return "not a whole number of milliseconds";
    }
    if ((p->type == (uint8_t)FSW_PARAM_U8 && (fsw_real_t)(uint8_t)value != value)
        || (p->type == (uint8_t)FSW_PARAM_U16 && (fsw_real_t)(uint16_t)value != value)
        || (p->type == (uint8_t)FSW_PARAM_U32 && (fsw_real_t)(uint32_t)value != value)) {
        return "not an integer";
    }
    return 0;
}

fsw_status_t fsw_param_write(const fsw_param_t *p, void *base, fsw_real_t value)
{
    unsigned char *m;
    if (p == 0 || base == 0) {
        return FSW_ERR_NULL;
    }
    if (fsw_param_error(p, value) != 0) {
        return FSW_ERR_CONFIG;
    }
    m = (unsigned char *)base + p->offset;
    switch (p->type) {
    case FSW_PARAM_REAL:
    case FSW_PARAM_PERIOD:
        *(fsw_real_t *)(void *)m = value;
        break;
    case FSW_PARAM_U8:
        *(uint8_t *)m = (uint8_t)value;
        break;
    case FSW_PARAM_U16:
        *(uint16_t *)(void *)m = (uint16_t)value;
        break;
    case FSW_PARAM_U32:
        *(uint32_t *)(void *)m = (uint32_t)value;
        break;
    default:
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}

fsw_status_t fsw_param_read(const fsw_param_t *p, const void *base, fsw_real_t *value)
{
    const unsigned char *m;
    if (p == 0 || base == 0 || value == 0) {
        return FSW_ERR_NULL;
    }
    m = (const unsigned char *)base + p->offset;
    switch (p->type) {
    case FSW_PARAM_REAL:
    case FSW_PARAM_PERIOD:
        *value = *(const fsw_real_t *)(const void *)m;
        break;
    case FSW_PARAM_U8:
        *value = (fsw_real_t)*(const uint8_t *)m;
        break;
    case FSW_PARAM_U16:
        *value = (fsw_real_t)*(const uint16_t *)(const void *)m;
        break;
    case FSW_PARAM_U32:
        *value = (fsw_real_t)*(const uint32_t *)(const void *)m;
        break;
    default:
        return FSW_ERR_CONFIG;
    }
    return FSW_OK;
}
