"""HCW closed forms (2) against the matrix exponential of the linear system."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from sim import constants as c
from sim import hcw, orbit

W0 = float(orbit.mean_motion(c.R_EARTH_M + 340e3))


def _expm_solution(p0: np.ndarray, v0: np.ndarray, u: float, t: float) -> np.ndarray:
    """Augmented 7-state system [s; u] integrated exactly by expm (independent of the closed form)."""
    M = np.zeros((7, 7))
    M[:6, :6] = hcw.system_matrix(W0)
    M[3, 6] = 1.0
    s0 = np.concatenate([p0, v0, [u]])
    return expm(M * t) @ s0


@pytest.mark.parametrize("u", [0.0, 2.5e-6, -4e-6])
def test_closed_form_matches_linear_system(u: float) -> None:
    rng = np.random.default_rng(0)
    for _ in range(5):
        p0 = rng.normal(0, 100, 3)
        v0 = rng.normal(0, 0.1, 3)
        for t in (0.0, 100.0, 3000.0, 20000.0):
            pos, vel = hcw.constant_u(p0, v0, W0, u, [t])
            ref = _expm_solution(p0, v0, u, t)
            np.testing.assert_allclose(pos[0], ref[:3], atol=1e-6 * (1 + np.abs(ref[:3]).max()))
            np.testing.assert_allclose(vel[0], ref[3:6], atol=1e-9 * (1 + np.abs(ref[3:6]).max()))


def test_free_constants_are_the_papers() -> None:
    p0 = np.array([10.0, -3.0, 2.0])
    v0 = np.array([0.02, 0.01, -0.005])
    C = hcw.constants(p0, v0, W0)
    np.testing.assert_allclose(C, [v0[0] / W0 + 2 * p0[2], v0[2] / W0, -3 * p0[2] - 2 * v0[0] / W0,
                                   p0[0] - 2 * v0[2] / W0, v0[1] / W0, p0[1]])
    # drift of -3 C1 w per orbit period along x (with the periodic terms back in phase)
    T = 2 * math.pi / W0
    pos, _ = hcw.free(p0, v0, W0, [0.0, T])
    assert pos[1, 0] - pos[0, 0] == pytest.approx(-3 * C[0] * W0 * T, rel=1e-12)
    assert pos[1, 2] == pytest.approx(pos[0, 2], abs=1e-9)


def test_c1_evolves_linearly_and_required_u_closes_the_trajectory() -> None:
    p0 = np.array([-40.0, 5.0, 3.0])
    v0 = np.array([0.03, 0.0, 0.01])
    c1_0 = float(hcw.c1(p0, v0, W0))
    dT = 5400.0
    u = float(hcw.required_u(c1_0, W0, dT))
    t = np.linspace(0, dT, 7)
    pos, vel = hcw.constant_u(p0, v0, W0, u, t)
    np.testing.assert_allclose(hcw.c1(pos, vel, W0), c1_0 + u * t / W0, atol=1e-9)
    assert abs(hcw.c1(pos[-1], vel[-1], W0)) < 1e-9
    # afterwards free motion is bounded: no secular x drift over the next orbit
    T = 2 * math.pi / W0
    pf, _ = hcw.free(pos[-1], vel[-1], W0, [0.0, T])
    assert abs(pf[1, 0] - pf[0, 0]) < 1e-6
