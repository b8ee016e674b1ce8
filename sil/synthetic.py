"""A fixed synthetic input sequence for transport checks without the simulator.

The parity of inproc and vcan (tests/py/test_can_vcan.py), of the in-library bus and python-can's
(tests/py/test_sil_fastpath.py) and the transport benchmark (python -m sil.bench transport) feed
the nodes plausible sensor frames from here: a circular orbit, a turning field, a drifting relative
state and a slowly turning attitude, deterministic for a given Generator.
"""
from __future__ import annotations

import math

import numpy as np

from sil.transport import NodeInputs
from sim import constants, orbit
from sim.attitude import quat_from_axis_angle


def synthetic_inputs(n_cycles: int, rng: np.random.Generator, *, n_nodes: int = 2, dt_s: float = 1.0,
                     attitude: bool = True) -> list[tuple[int, float, list[NodeInputs]]]:
    """Plausible, deterministic sensor inputs without the simulator, for transport checks (parity of
    inproc and vcan, benchmarks): a circular orbit of radius 6711 km at 51.6 deg, a field of ~40 uT turning twice
    per orbit plus 300 nT noise, a drifting relative state, a slowly turning attitude. Every 13th
    cycle has no MAG, every 4th no GNSS, every 7th no relative state, to exercise the node's
    handling of absent frames. Returns (counter, t_s, inputs) per cycle. No dynamics are integrated:
    the orbit is sim.orbit's circular state, the rest closed-form time functions."""
    r0, inc = 6711.0e3, math.radians(51.6)          # orbit radius 6711 km (340 km above a 6371 km Earth)
    w0 = math.sqrt(constants.MU_EARTH_M3_S2 / r0**3)
    out: list[tuple[int, float, list[NodeInputs]]] = []
    for k in range(n_cycles):
        t = k * dt_s
        ins: list[NodeInputs] = []
        for j in range(n_nodes):
            u = w0 * t - j * 1.5e-5
            r, v = orbit.circular_state(r0 - constants.R_EARTH_M, inc, 0.0, u)
            b = 40e-6 * np.array([math.cos(2 * u + 0.3 * j), 0.5 * math.sin(u), math.sin(2 * u)])
            b = b + rng.normal(0.0, 300e-9, 3)
            rel_p = np.array([100.0 + 0.2 * t, 2.0 * math.sin(w0 * t), -3.0 + 0.5 * math.cos(w0 * t)])
            rel_v = np.array([0.2, 2.0 * w0 * math.cos(w0 * t), -0.5 * w0 * math.sin(w0 * t)]) + rng.normal(0, 1e-4, 3)
            ang = 0.01 * t + 0.2 * j
            axis = np.array([0.3, -0.5, 0.81]) / np.linalg.norm([0.3, -0.5, 0.81])
            q = quat_from_axis_angle(axis, ang)
            rate = 0.01 * axis + rng.normal(0, 1e-5, 3)
            ins.append(NodeInputs(mag_body_T=b, mag_new=k % 13 != 12, r_eci_m=r, v_eci_m_s=v, gnss_new=k % 4 != 3,
                                  rel_pos_m=rel_p, rel_vel_m_s=rel_v, rel_new=k % 7 != 6,
                                  q_body_orb=q if attitude else None, rate_body_orb_rad_s=rate if attitude else None))
        out.append((k, t, ins))
    return out

