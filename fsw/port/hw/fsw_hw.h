/* The satellite hardware the flight code drives, as compile-time facts of
 * this port: not configuration. The flight library includes it (every build
 * that links the flight code, inproc, socketcan and the Cortex-M image, adds
 * -I$(FSW_HW_DIR), mk/fsw.mk); another satellite is another directory with
 * its own fsw_hw.h, chosen with `make FSW_HW_DIR=...`.
 *
 * What is here bounds what software may ask of the hardware: a config above
 * it is refused (fsw_cycle_config_set, fsw_cycle_init), and a command above
 * it never leaves the cycle (clamped, FSW_FAULT_ACT_LIMIT). */
#ifndef FSW_HW_H
#define FSW_HW_H

#include "fsw_types.h"

/* Magnetorquer dipole the coils and their drivers can produce, per body
 * axis, A m^2 (the paper's Table 1: 0.3 A m^2 on each axis). */
#define FSW_HW_TORQUER_MAX_X_AM2 FSW_C(0.3)
#define FSW_HW_TORQUER_MAX_Y_AM2 FSW_C(0.3)
#define FSW_HW_TORQUER_MAX_Z_AM2 FSW_C(0.3)

/* The weakest axis: the largest per-axis limit config m_max_Am2 may set. */
#define FSW_HW_MIN_(a, b) (((a) < (b)) ? (a) : (b))
#define FSW_HW_TORQUER_MAX_AM2 \
    FSW_HW_MIN_(FSW_HW_MIN_(FSW_HW_TORQUER_MAX_X_AM2, FSW_HW_TORQUER_MAX_Y_AM2), FSW_HW_TORQUER_MAX_Z_AM2)

#endif /* FSW_HW_H */
