#!/usr/bin/env python3
"""Generates tests/c/plant_vectors.h: the Python plant's kernels evaluated on shared cases.

    python tests/c/gen_plant_vectors.py --write   # rewrite tests/c/plant_vectors.h (make plant-vectors-gen)
    python tests/c/gen_plant_vectors.py --check   # exit 1 if it differs from what this would write

The C unit tests carry their own attitude plant (tests/c/fsw_test.h: Euler's equations, A_body_orb
kinematics in the orbital frame of a circular orbit, gravity gradient (13), direct dipole (14)); the
SIL's plant is sim/_kernels.py (ECI orbit, q_body_eci, the dipole's vector form). The two are
written independently on purpose; tests/c/test_plant.c checks that they agree on the cases here:
circular two-body orbits (the C plant's world: no J2, no drag), random attitudes, rates, dipoles,
disturbance torques, with and without gravity gradient. For each case the header holds the C plant's
inputs and what the kernels give: the body rate derivative (kernel deriv), the rate relative to the
orbital frame and the field in body axes (kernel observe), and dA_body_orb/dt built from the kernel's
quaternion derivative and its orbital frame (whose rate is (0, |r x v| / r^2, 0) in orbital axes).

numba's transcendental functions may differ in the last bits between machines, so --check compares
the numbers with a relative tolerance of 1e-12 (far below the C test's tolerances, far above the
machine differences) and the text around them exactly.
"""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "fsw"))
from gen_sync import check_mode, sync  # noqa: E402  (fsw/gen_sync.py: run as a script, not a package)

from sim import _kernels as k  # noqa: E402
from sim import constants as c  # noqa: E402
from sim import orbit  # noqa: E402
from sim.plant import PlantConfig, kernel_params  # noqa: E402

OUT = ROOT / "tests" / "c" / "plant_vectors.h"
N_CASES = 24
SEED = 20251218
CHECK_RTOL = 1e-12


def _c_define(path: Path, name: str) -> float:
    m = re.search(rf"^#define\s+{name}\s+([-+0-9.eE]+)", path.read_text(encoding="ascii"), re.M)
    if m is None:
        raise SystemExit(f"gen_plant_vectors.py: {name} not found in {path.relative_to(ROOT)}")
    return float(m.group(1))


def _same_constants() -> None:
    """The two plants must share their constants, or their agreement would mean nothing."""
    mu_c = _c_define(ROOT / "fsw" / "include" / "fsw_constants.h", "FSW_MU_EARTH_M3_S2_VALUE")
    mue_c = _c_define(ROOT / "tests" / "c" / "fsw_test.h", "TEST_MU_E_T_M3")
    if mu_c != c.MU_EARTH_M3_S2 or mue_c != c.PAPER_MU_E_T_M3:
        raise SystemExit(f"gen_plant_vectors.py: C test plant constants (mu {mu_c}, mu_e {mue_c}) differ from "
                         f"sim/constants.py ({c.MU_EARTH_M3_S2}, {c.PAPER_MU_E_T_M3})")


def _mat(t: tuple[float, ...]) -> np.ndarray:
    return np.array(t[:9], dtype=float).reshape(3, 3)


def _case(rng: np.random.Generator, i: int) -> dict[str, object]:
    radius = 6.711e6 if i == 0 else rng.uniform(6.6e6, 7.4e6)
    incl = rng.uniform(0.05, math.pi - 0.05)
    raan = rng.uniform(0.0, 2.0 * math.pi)
    u = rng.uniform(0.0, 2.0 * math.pi)
    while True:     # principal moments of a rigid body (triangle inequality)
        J = np.array([1.2e-2, 1.1e-2, 0.5e-2]) * rng.uniform(0.6, 1.4, 3)
        if 2.0 * J.max() < J.sum():
            break
    gg = i % 4 != 3
    q_bo = rng.standard_normal(4)
    q_bo /= np.linalg.norm(q_bo)
    w = rng.normal(0.0, 0.02, 3) if i % 3 else rng.normal(0.0, 1e-3, 3)
    m = rng.uniform(-0.2, 0.2, 3)
    tau = rng.normal(0.0, 1e-6, 3)

    r, v = orbit.circular_state(radius - c.R_EARTH_M, incl, raan, u)
    cfg = PlantConfig(field_model="direct_dipole", drag=False, j2=False, gravity_gradient=gg,
                      inertia_kg_m2=tuple(J), initial_rate_rad_s=(0.0, 0.0, 0.0))
    P, G, H = kernel_params(cfg)
    f = k.orbital_frame(*r, *v)
    A_oe = _mat(f)
    hn, rn = f[9], f[10]
    A_be = _mat(k.quat_dcm(*q_bo)) @ A_oe
    q_be = np.array(k.dcm_quat(*A_be.ravel()))
    A_be = _mat(k.quat_dcm(*q_be))
    A_bo = A_be @ A_oe.T
    X = np.concatenate([r, v, q_be, w])[None, :]
    d = np.empty(k.N_STATE)
    k.deriv(1.0, 0.0, X[0], m, tau, 0.0, P, G, H, d)      # the axial dipole does not depend on the Earth angle
    n = 1
    q_o, rate, b_body, b_eci = np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    alpha, drag_x, env = np.empty(n), np.empty(n), np.empty((n, k.ENV_SIZE))
    k.observe(X, 0.0, np.zeros(n), P, G, H, q_o, rate, b_body, b_eci, alpha, drag_x,
              np.empty((0, 3)), np.empty((0, 3)), np.empty(0), env)
    dq = d[6:10]
    # A(q) is a quadratic form in q, so its derivative along dq is exactly (A(q + s dq) - A(q - s dq)) / (2 s)
    # for any s; s = a power of two near 1/|dq| keeps the difference of order one (no cancellation)
    s = 2.0 ** round(-math.log2(float(np.linalg.norm(dq))))
    dA_be = (_mat(k.quat_dcm(*(q_be + s * dq))) - _mat(k.quat_dcm(*(q_be - s * dq)))) / (2.0 * s)
    w_orb = hn / (rn * rn)
    skew_w = np.array([[0.0, 0.0, w_orb], [0.0, 0.0, 0.0], [-w_orb, 0.0, 0.0]])     # [(0, w_orb, 0) x]
    dA_bo = dA_be @ A_oe.T + A_bo @ skew_w
    return {"J": J, "r": float(rn), "incl": incl, "u": u, "gg": int(gg), "A": A_bo, "w": w, "m": m, "tau": tau,
            "dw": d[10:13], "rate_bo": rate[0], "b_body": b_body[0], "dA": dA_bo}


def _fmt(a: np.ndarray | float) -> str:
    v = np.atleast_1d(np.asarray(a, dtype=float)).ravel()
    return ", ".join(f"{x:.17g}" for x in v)


def _rows(m: np.ndarray) -> str:
    return "{" + ", ".join("{" + _fmt(m[i]) + "}" for i in range(3)) + "}"


def generate() -> str:
    _same_constants()
    rng = np.random.default_rng(SEED)
    rows = []
    for i in range(N_CASES):
        cs = _case(rng, i)
        rows.append(
            f"    {{{{{_fmt(cs['J'])}}}, {_fmt(cs['r'])}, {_fmt(cs['incl'])}, {_fmt(cs['u'])}, {cs['gg']},\n"
            f"     {_rows(cs['A'])},\n"
            f"     {{{_fmt(cs['w'])}}}, {{{_fmt(cs['m'])}}}, {{{_fmt(cs['tau'])}}},\n"
            f"     {{{_fmt(cs['dw'])}}}, {{{_fmt(cs['rate_bo'])}}}, {{{_fmt(cs['b_body'])}}},\n"
            f"     {_rows(cs['dA'])}}},")
    body = "\n".join(rows)
    return f"""/* GENERATED by tests/c/gen_plant_vectors.py: do not edit by hand (make plant-vectors-gen).
 * The SIL plant's kernels (sim/_kernels.py deriv and observe) at {N_CASES} random states of a circular
 * two-body orbit with the direct dipole field, for tests/c/test_plant.c: the C test plant of
 * fsw_test.h must give the same derivatives. SI units; A = A_body_orb; u = argument of latitude. */
#ifndef PLANT_VECTORS_H
#define PLANT_VECTORS_H

typedef struct {{
    double J_kg_m2[3];          /* principal inertia */
    double r_m;                 /* orbit radius */
    double incl_rad;
    double u_rad;               /* argument of latitude now */
    int gg;                     /* gravity gradient on */
    double A[3][3];             /* A_body_orb */
    double w_rad_s[3];          /* absolute body rate, body axes */
    double m_Am2[3];            /* dipole */
    double tau_Nm[3];           /* disturbance torque, body axes */
    double dw_rad_s2[3];        /* kernel: d omega / dt */
    double rate_bo_rad_s[3];    /* kernel: rate relative to the orbital frame, body axes */
    double b_body_T[3];         /* kernel: field, body axes */
    double dA_per_s[3][3];      /* kernel: d A_body_orb / dt */
}} plant_vector_t;

static const plant_vector_t plant_vectors[] = {{
{body}
}};

#define PLANT_N_VECTORS (sizeof plant_vectors / sizeof plant_vectors[0])

#endif /* PLANT_VECTORS_H */
"""


def _numbers(text: str) -> list[float]:
    body = re.sub(r"/\*.*?\*/", "", text.split("plant_vectors[] = {", 1)[-1], flags=re.S)
    return [float(x) for x in re.findall(r"[-+]?\d+\.?\d*(?:[eE][-+]?\d+)?", body)]


def _stale(path: Path, new: str) -> bool:
    old = path.read_text()
    strip = re.compile(r"[-+]?\d+\.?\d*(?:[eE][-+]?\d+)?")
    if strip.sub("#", old) != strip.sub("#", new):
        return True
    a, b = _numbers(old), _numbers(new)
    return len(a) != len(b) or any(abs(x - y) > CHECK_RTOL * max(abs(x), abs(y), 1e-300) for x, y in zip(a, b))


def main(argv: list[str] | None = None) -> int:
    check = check_mode(argv, __doc__)
    return sync({OUT: generate()}, ROOT, check, "tests/c/gen_plant_vectors.py", "sim/_kernels.py",
                "plant-vectors-gen", _stale)


if __name__ == "__main__":
    sys.exit(main())
