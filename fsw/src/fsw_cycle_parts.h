/* The parts of one flight cycle that fsw_cycle.c sequences (private to
 * fsw/src): input plausibility and ages (fsw_inputs.c) and the EKF's orbit,
 * field and filter glue (fsw_nav_glue.c). Each part works on the cycle's
 * state and ORs what it finds into the cycle's fault word. */
#ifndef FSW_CYCLE_PARTS_H
#define FSW_CYCLE_PARTS_H

#include "fsw_cycle.h"

/* An age that never saw an accepted sample. */
#define FSW_CYCLE_AGE_NEVER 0xffffffffu

/* What the inputs of this cycle allow. */
typedef struct {
    bool mag_new;      /* a magnetometer sample accepted this cycle (EKF update) */
    bool b;            /* field fresh and not rejected */
    bool dbdt;         /* b and the filter's dB/dt valid */
    bool gnss_new;     /* a GNSS fix accepted this cycle */
    bool gnss;         /* GNSS fresh and not rejected */
    bool rel;          /* relative state fresh and not rejected */
} fsw_inputs_valid_t;

/* The fault word's channel for a module status: 0 for FSW_OK, else fault. */
uint32_t fsw_cycle_fault_of(fsw_status_t st, uint32_t fault);

/* fsw_inputs.c. Input history reset (init), the mission-time check, then
 * each input's plausibility, age and staleness fault. */
void fsw_inputs_reset(fsw_cycle_state_t *s);
void fsw_inputs_time(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults);
void fsw_inputs_mag(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_inputs_valid_t *v, uint32_t *faults);
void fsw_inputs_gnss(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_inputs_valid_t *v, uint32_t *faults);
void fsw_inputs_rel(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, fsw_inputs_valid_t *v, uint32_t *faults);
/* Attitude frames (truth source): accepted, held by propagation, or stale.
 * Returns whether the attitude in use is valid. */
bool fsw_inputs_att_truth(fsw_cycle_state_t *s, const fsw_cycle_in_t *in, uint32_t *faults);

/* fsw_nav_glue.c. The EKF source's attitude: catch-up over lost ticks, the
 * carried orbit, the model field, the update; returns whether the estimate
 * is usable. */
bool fsw_nav_attitude(fsw_cycle_state_t *s, const fsw_inputs_valid_t *v, uint32_t *faults);
/* The prior of the next cycle: the filter carried over one period with the
 * dipole just commanded. */
void fsw_nav_predict(fsw_cycle_state_t *s, const fsw_vec3_t *dipole_Am2, uint32_t *faults);
/* The estimate into s->ekf_out (init and every step). FSW_OK, or
 * FSW_ERR_CONFIG for a filter state that cannot report. */
fsw_status_t fsw_nav_get(fsw_cycle_state_t *s);

#endif /* FSW_CYCLE_PARTS_H */
