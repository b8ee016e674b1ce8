/* The C test plant (fsw_test.h) against the SIL plant's kernels (sim/_kernels.py).
 *
 * The closed-loop C tests trust tp_deriv / tp_advance as their world; the SIL trusts the kernels.
 * The two are written independently (orbital-frame DCM and the field formula (14) here; ECI
 * quaternion and the dipole's vector form there), so their agreement on the shared cases of
 * plant_vectors.h (generated from the kernels by tests/c/gen_plant_vectors.py) checks both.
 *
 * Both sides compute in double whatever fsw_real_t is, and the equations are the same, so they
 * differ by round-off only: each quantity is a sum of a few products formed in a different order
 * and frame in the two codes (the field via (14) or the vector dipole, the attitude via A or q),
 * each side's result within a few roundings (2^-53 = DBL_EPSILON / 2 each) of its largest term.
 * TOL_ROUND = 16 DBL_EPSILON of the largest term bounds that (the test prints the worst case seen,
 * 1.7 DBL_EPSILON when written); a sign error or a missing term in either plant is off by the size
 * of a term, ~1e15 times more. */
#include "fsw_test.h"
#include "plant_vectors.h"

#define TOL_ROUND (16.0 * DBL_EPSILON)

static double norm3(const double v[3])
{
    return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static double vmax3(const double v[3])
{
    return fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
}

/* The C plant in the state of case c. */
static void setup(const plant_vector_t *c, test_plant_t *p)
{
    const double r3 = c->r_m * c->r_m * c->r_m;
    int i, j;
    tp_init_paper(p);
    for (i = 0; i < 3; ++i) {
        p->J[i] = c->J_kg_m2[i];
        p->w[i] = c->w_rad_s[i];
        for (j = 0; j < 3; ++j) {
            p->A[i][j] = c->A[i][j];
        }
    }
    p->w0 = sqrt(TEST_MU_M3_S2 / r3);
    p->wu = 1.0;                /* the field's argument of latitude is t: evaluate at t = u */
    p->t = c->u_rad;
    p->incl = c->incl_rad;
    p->b0_T = TEST_MU_E_T_M3 / r3;
    p->gg_scale = c->gg ? 1.0 : 0.0;
}

static double worst;    /* largest |C - kernel| / (largest term) seen, for the message */

static void check(double got, double want, double scale, const char *what, size_t i)
{
    const double d = fabs(got - want) / scale;
    if (d > worst) {
        worst = d;
    }
    if (!(d <= TOL_ROUND)) {
        print_error("case %zu %s: C plant %.17g, kernel %.17g, |diff| %.3g of the largest term %.3g\n", i, what,
                    got, want, d, scale);
        fail();
    }
}

static void test_field_and_relative_rate_match_the_kernels(void **state)
{
    size_t i;
    int j;
    (void)state;
    for (i = 0; i < PLANT_N_VECTORS; ++i) {
        const plant_vector_t *c = &plant_vectors[i];
        test_plant_t p;
        double b[3], om[3];
        setup(c, &p);
        tp_field_body(&p, b);
        tp_rel_rate(&p, (const double(*)[3])p.A, p.w, om);
        for (j = 0; j < 3; ++j) {
            check(b[j], c->b_body_T[j], norm3(c->b_body_T), "B_body", i);
            check(om[j], c->rate_bo_rad_s[j], vmax3(c->w_rad_s) + p.w0, "Omega", i);
        }
    }
}

static void test_derivatives_match_the_kernels(void **state)
{
    size_t i;
    int j, l;
    (void)state;
    for (i = 0; i < PLANT_N_VECTORS; ++i) {
        const plant_vector_t *c = &plant_vectors[i];
        test_plant_t p;
        double dA[3][3], dw[3], b[3], jmin, jmax, scale;
        setup(c, &p);
        tp_deriv(&p, p.t, (const double(*)[3])p.A, p.w, c->m_Am2, c->tau_Nm, dA, dw);
        tp_field_body(&p, b);
        jmin = fmin(c->J_kg_m2[0], fmin(c->J_kg_m2[1], c->J_kg_m2[2]));
        jmax = fmax(c->J_kg_m2[0], fmax(c->J_kg_m2[1], c->J_kg_m2[2]));
        /* the largest torque term over the smallest moment: m x B, gravity gradient, w x Jw, tau */
        scale = (norm3(c->m_Am2) * norm3(b) + (c->gg ? 3.0 * p.w0 * p.w0 * jmax : 0.0)
                 + jmax * norm3(c->w_rad_s) * norm3(c->w_rad_s) + norm3(c->tau_Nm)) / jmin;
        for (j = 0; j < 3; ++j) {
            check(dw[j], c->dw_rad_s2[j], scale, "domega/dt", i);
            for (l = 0; l < 3; ++l) {
                check(dA[j][l], c->dA_per_s[j][l], norm3(c->w_rad_s) + p.w0, "dA/dt", i);
            }
        }
    }
    print_message("C test plant vs kernels: worst |diff| %.3g eps of the largest term (tolerance %.0f eps), "
                  "%zu cases\n", worst / DBL_EPSILON, TOL_ROUND / DBL_EPSILON, (size_t)PLANT_N_VECTORS);
}

/* The comparison is not empty: the cases span gravity gradient on and off, and a plant with the
 * gravity-gradient sign flipped would fail it. */
static void test_a_wrong_plant_is_caught(void **state)
{
    size_t i, n_gg = 0, n_off = 0;
    double off_by = 0.0;
    (void)state;
    for (i = 0; i < PLANT_N_VECTORS; ++i) {
        const plant_vector_t *c = &plant_vectors[i];
        test_plant_t p;
        double dA[3][3], dw[3], dw_flip[3];
        int j;
        if (!c->gg) {
            ++n_off;
            continue;
        }
        ++n_gg;
        setup(c, &p);
        tp_deriv(&p, p.t, (const double(*)[3])p.A, p.w, c->m_Am2, c->tau_Nm, dA, dw);
        p.gg_scale = -1.0;
        tp_deriv(&p, p.t, (const double(*)[3])p.A, p.w, c->m_Am2, c->tau_Nm, dA, dw_flip);
        for (j = 0; j < 3; ++j) {
            off_by = fmax(off_by, fabs(dw_flip[j] - c->dw_rad_s2[j]) / (fabs(dw[j] - c->dw_rad_s2[j]) + 1e-300));
        }
    }
    assert_true(n_gg > 0 && n_off > 0);
    assert_true(off_by > 1e6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_field_and_relative_rate_match_the_kernels),
        cmocka_unit_test(test_derivatives_match_the_kernels),
        cmocka_unit_test(test_a_wrong_plant_is_caught),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
