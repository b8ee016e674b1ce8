/* EKF configuration: defaults (docs/fsw-ekf.md, "Constants"), the range check
 * and the parameter table. */
#include "fsw_ekf_internal.h"

/* ---------------------------------------------------------------- config */

fsw_status_t fsw_ekf_config_default(fsw_ekf_config_t *c)
{
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    c->inertia_kg_m2 = fsw_vec3(FSW_C(1.2e-2), FSW_C(1.1e-2), FSW_C(0.5e-2));
    c->ctrl_duty = FSW_C(1.0);
    c->mag_sigma_T = FSW_C(300e-9);
    c->mag_min_T = FSW_C(5e-6);
    c->mag_max_T = FSW_C(1e-4);
    c->q_att_rad2_s = FSW_C(1e-12);
    c->q_torque_Nm2_s = FSW_C(1e-14);
    c->q_bias_T2_s = FSW_C(1e-18);
    c->q_tau_Nm2_s = FSW_C(1e-19);
    c->n_hyp = 4;
    c->sigma0_att_perp_rad = FSW_C(0.1);
    c->sigma0_att_about_rad = FSW_C(0.8);
    c->sigma0_rate_rad_s = FSW_C(0.02);
    c->sigma0_bias_T = FSW_C(1e-6);
    c->sigma0_tau_Nm = FSW_C(5e-7);
    c->dist_model = (uint8_t)FSW_EKF_DIST_CONST;
    c->dist2_model = (uint8_t)FSW_EKF_DIST_NONE;
    c->sigma0_dist2 = FSW_C(5e-7);
    c->q_dist2 = FSW_C(0.0);
    c->gate_nis = FSW_C(16.27);
    c->nis_window = FSW_C(50.0);
    c->trial_updates = 600;
    c->trial_nis_max = FSW_C(12.0);
    c->conv_sigma_rad = FSW_C(0.0524);
    c->conv_nis_max = FSW_C(6.0);
    c->conv_updates = 1800;
    c->div_nis = FSW_C(30.0);
    c->div_sigma_rad = FSW_C(0.7);
    c->max_rejects = 60;
    c->aero_cp_m = fsw_vec3(FSW_C(0.0), FSW_C(0.0), FSW_C(0.0));
    c->aero_face_m2 = c->aero_cp_m;
    c->aero_sign_updates = 120;
    c->underweight = FSW_C(1.0);
    c->underweight_sigma_rad = FSW_C(0.02);
    c->use_sigma_rad = FSW_C(4.0);
    c->dt_max_s = FSW_C(10.0);
    c->rate_max_rad_s = FSW_C(0.35);
    c->bias_max_T = FSW_C(2e-5);
    c->tau_max_Nm = FSW_C(1e-5);
    c->dipole_max_Am2 = FSW_C(1.0);
    return FSW_OK;
}

fsw_status_t fsw_ekf_config_check(const fsw_ekf_config_t *c)
{
    int i;
    bool ok = true;
    if (c == 0) {
        return FSW_ERR_NULL;
    }
    for (i = 0; i < 3; ++i) {
        ok = ok && in_range(c->inertia_kg_m2.v[i], FSW_C(1e-5), FSW_C(10.0));
    }
    ok = ok && in_range(c->ctrl_duty, FSW_C(1e-3), FSW_C(1.0));
    ok = ok && in_range(c->mag_sigma_T, FSW_C(1e-9), FSW_C(1e-5));
    ok = ok && in_range(c->mag_min_T, FSW_C(0.0), FSW_C(1e-4));
    ok = ok && in_range(c->mag_max_T, c->mag_min_T + FSW_C(1e-7), FSW_C(1e-3));
    ok = ok && in_range(c->q_att_rad2_s, FSW_C(0.0), FSW_C(1e-2));
    ok = ok && in_range(c->q_torque_Nm2_s, FSW_C(0.0), FSW_C(1e-8));
    ok = ok && in_range(c->q_bias_T2_s, FSW_C(0.0), FSW_C(1e-12));
    ok = ok && in_range(c->q_tau_Nm2_s, FSW_C(0.0), FSW_C(1e-10));
    ok = ok && c->n_hyp >= 1 && c->n_hyp <= 8;
    ok = ok && in_range(c->sigma0_att_perp_rad, FSW_C(1e-4), FSW_C(1.0));
    ok = ok && in_range(c->sigma0_att_about_rad, FSW_C(1e-4), FSW_C(2.0));
    ok = ok && in_range(c->sigma0_rate_rad_s, FSW_C(1e-6), FSW_C(0.5));
    ok = ok && in_range(c->sigma0_bias_T, FSW_C(1e-9), FSW_C(1e-4));
    ok = ok && ((c->dist_model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? in_range(c->sigma0_tau_Nm, FSW_C(1e-8), FSW_C(1.0))
                                                               : in_range(c->sigma0_tau_Nm, FSW_C(1e-11), FSW_C(1e-4)));
    ok = ok && c->dist_model < (uint8_t)FSW_EKF_DIST_NONE && c->dist2_model < (uint8_t)FSW_EKF_DIST_COUNT;
    ok = ok && ((c->dist2_model == (uint8_t)FSW_EKF_DIST_DIPOLE) ? in_range(c->sigma0_dist2, FSW_C(1e-8), FSW_C(1.0))
                                                                : in_range(c->sigma0_dist2, FSW_C(1e-11), FSW_C(1e-4)));
    ok = ok && in_range(c->q_dist2, FSW_C(0.0), FSW_C(1e-10));
    ok = ok && in_range(c->gate_nis, FSW_C(3.0), FSW_C(1e4));
    ok = ok && in_range(c->nis_window, FSW_C(1.0), FSW_C(1e4));
    ok = ok && c->trial_updates >= 1;
    ok = ok && in_range(c->trial_nis_max, FSW_C(3.0), FSW_C(1e4));
    ok = ok && in_range(c->conv_sigma_rad, FSW_C(1e-4), FSW_C(1.0));
    ok = ok && in_range(c->conv_nis_max, FSW_C(1.0), FSW_C(1e4));
    ok = ok && c->conv_updates >= 1;
    ok = ok && in_range(c->div_nis, c->conv_nis_max, FSW_C(1e5));
    ok = ok && in_range(c->div_sigma_rad, c->conv_sigma_rad, FSW_C(4.0));
    ok = ok && c->max_rejects >= 1;
    for (i = 0; i < 3; ++i) {
        ok = ok && in_range(c->aero_cp_m.v[i], FSW_C(-1.0), FSW_C(1.0));
        ok = ok && in_range(c->aero_face_m2.v[i], FSW_C(0.0), FSW_C(100.0));
    }
    ok = ok && in_range(c->underweight, FSW_C(0.0), FSW_C(10.0));
    ok = ok && in_range(c->underweight_sigma_rad, FSW_C(0.0), FSW_C(4.0));
    ok = ok && in_range(c->use_sigma_rad, FSW_C(1e-4), FSW_C(4.0));
    ok = ok && in_range(c->dt_max_s, FSW_C(1e-3), FSW_C(10.0));
    ok = ok && in_range(c->rate_max_rad_s, FSW_C(1e-3), FSW_C(1.0));
    ok = ok && in_range(c->bias_max_T, FSW_C(1e-8), FSW_C(1e-3));
    ok = ok && in_range(c->tau_max_Nm, FSW_C(1e-9), FSW_C(1e-2));
    ok = ok && in_range(c->dipole_max_Am2, FSW_C(1e-3), FSW_C(1e2));
    return ok ? FSW_OK : FSW_ERR_CONFIG;
}

/* ---- parameter table (fsw_param.h) ------------------------------------ */

/* Ranges catch unit slips and nonsense; the finer rules are in
 * fsw_ekf_config_check. */
static const fsw_param_t PARAMS[] = {
    FSW_PARAM_R("inertia_x_kg_m2", fsw_ekf_config_t, inertia_kg_m2.v[0], 1e-5, 10.0),
    FSW_PARAM_R("inertia_y_kg_m2", fsw_ekf_config_t, inertia_kg_m2.v[1], 1e-5, 10.0),
    FSW_PARAM_R("inertia_z_kg_m2", fsw_ekf_config_t, inertia_kg_m2.v[2], 1e-5, 10.0),
    FSW_PARAM_R("ekf_ctrl_duty", fsw_ekf_config_t, ctrl_duty, 1e-3, 1.0),
    FSW_PARAM_R("ekf_mag_sigma_T", fsw_ekf_config_t, mag_sigma_T, 1e-9, 1e-5),
    FSW_PARAM_R("ekf_q_torque_Nm2_s", fsw_ekf_config_t, q_torque_Nm2_s, 0.0, 1e-8),
    FSW_PARAM_R("ekf_q_tau_Nm2_s", fsw_ekf_config_t, q_tau_Nm2_s, 0.0, 1e-8),
    FSW_PARAM_R("ekf_q_bias_T2_s", fsw_ekf_config_t, q_bias_T2_s, 0.0, 1e-10),
    FSW_PARAM_R("ekf_conv_sigma_rad", fsw_ekf_config_t, conv_sigma_rad, 1e-4, 1.0),
    FSW_PARAM_U16("ekf_conv_updates", fsw_ekf_config_t, conv_updates, 1.0, 60000.0),
    FSW_PARAM_R("ekf_gate_nis", fsw_ekf_config_t, gate_nis, 1.0, 1e4),
    FSW_PARAM_U8("ekf_n_hyp", fsw_ekf_config_t, n_hyp, 1.0, 8.0),
    FSW_PARAM_R("ekf_sigma0_tau_Nm", fsw_ekf_config_t, sigma0_tau_Nm, 1e-11, 1.0),
    FSW_PARAM_U8("ekf_dist_model", fsw_ekf_config_t, dist_model, 0.0, 2.0),
    FSW_PARAM_U8("ekf_dist2_model", fsw_ekf_config_t, dist2_model, 0.0, 3.0),
    FSW_PARAM_R("ekf_sigma0_dist2", fsw_ekf_config_t, sigma0_dist2, 1e-11, 1.0),
    FSW_PARAM_R("ekf_q_dist2", fsw_ekf_config_t, q_dist2, 0.0, 1e-10),
    FSW_PARAM_R("ekf_use_sigma_rad", fsw_ekf_config_t, use_sigma_rad, 1e-4, 4.0),
    FSW_PARAM_R("ekf_aero_cp_x_m", fsw_ekf_config_t, aero_cp_m.v[0], -1.0, 1.0),
    FSW_PARAM_R("ekf_aero_cp_y_m", fsw_ekf_config_t, aero_cp_m.v[1], -1.0, 1.0),
    FSW_PARAM_R("ekf_aero_cp_z_m", fsw_ekf_config_t, aero_cp_m.v[2], -1.0, 1.0),
    FSW_PARAM_U16("ekf_aero_sign_updates", fsw_ekf_config_t, aero_sign_updates, 0.0, 60000.0)
};

const fsw_param_table_t fsw_ekf_params = FSW_PARAM_TABLE(PARAMS);
