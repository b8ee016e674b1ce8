"""Why the plant's inner step is compiled with numba: cost of one RK4 step of the
same physics (two-body orbit, inclined dipole, gravity gradient, m x B, Euler,
quaternion kinematics) written as vectorised numpy over n satellites.

    .venv/bin/python -m sim.bench.numpy_rk4_bench

This is a measurement aid only (nothing imports it); the plant uses sim.dynamics.
"""
from __future__ import annotations

import time

import numpy as np

MU = 3.986004418e14
OMEGA_E = 7.2921150e-5
G_ECEF = np.array([-1410.3, 4545.5, -29350.0]) * 1e-9
A3 = 6371.2e3 ** 3
J = np.array([1.2e-2, 1.1e-2, 0.5e-2])


def deriv(t: float, x: np.ndarray, m: np.ndarray) -> np.ndarray:
    r = x[:, 0:3]
    v = x[:, 3:6]
    q = x[:, 6:10]
    w = x[:, 10:13]
    rn2 = np.einsum("ij,ij->i", r, r)[:, None]
    rn = np.sqrt(rn2)
    acc = -MU * r / (rn2 * rn)
    th = OMEGA_E * t
    c, s = np.cos(th), np.sin(th)
    g = np.array([c * G_ECEF[0] - s * G_ECEF[1], s * G_ECEF[0] + c * G_ECEF[1], G_ECEF[2]])
    gr = (r @ g)[:, None]
    b_eci = A3 * (3.0 * gr * r - rn2 * g) / (rn2 * rn2 * rn)
    qv = q[:, 0:3]
    q0 = q[:, 3:4]
    # A v = (q0^2 - |qv|^2) v + 2 (qv.v) qv - 2 q0 (qv x v)
    def rot(vec: np.ndarray) -> np.ndarray:
        return ((q0 * q0 - np.einsum("ij,ij->i", qv, qv)[:, None]) * vec
                + 2.0 * np.einsum("ij,ij->i", qv, vec)[:, None] * qv
                - 2.0 * q0 * np.cross(qv, vec))
    b_b = rot(b_eci)
    rb = rot(r) / rn
    tq = 3.0 * MU / (rn2 * rn) * np.cross(rb, J * rb) + np.cross(m, b_b)
    wdot = (tq - np.cross(w, J * w)) / J
    qdot = np.empty_like(q)
    qdot[:, 0:3] = 0.5 * (q0 * w + np.cross(qv, w))
    qdot[:, 3] = -0.5 * np.einsum("ij,ij->i", qv, w)
    return np.concatenate([v, acc, qdot, wdot], axis=1)


def rk4(t: float, x: np.ndarray, dt: float, m: np.ndarray) -> np.ndarray:
    k1 = deriv(t, x, m)
    k2 = deriv(t + 0.5 * dt, x + 0.5 * dt * k1, m)
    k3 = deriv(t + 0.5 * dt, x + 0.5 * dt * k2, m)
    k4 = deriv(t + dt, x + dt * k3, m)
    xn = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    xn[:, 6:10] /= np.linalg.norm(xn[:, 6:10], axis=1, keepdims=True)
    return xn


def main() -> None:
    for n in (2, 100):
        x = np.zeros((n, 13))
        x[:, 0] = 6718137.0
        x[:, 4] = np.sqrt(MU / 6718137.0)
        x[:, 9] = 1.0
        x[:, 10:13] = np.radians(1.0)
        m = np.zeros((n, 3))
        steps = 5000
        t0 = time.perf_counter()
        for k in range(steps):
            x = rk4(float(k), x, 1.0, m)
        dt = (time.perf_counter() - t0) / steps
        print(f"numpy RK4 step, n = {n:3d}: {dt * 1e6:7.1f} us per step")


if __name__ == "__main__":
    main()
