"""sim.drift's osculating -> mean map against Basilisk's orbitalMotion.clMeanOscMap, by hand.

Basilisk is not a dependency (it pins other versions of our packages), so the comparison runs in
three steps with two interpreters:

    .venv/bin/python -m sim.bench.basilisk_mean_elements states /tmp/oe_states.json
    python3 -m venv /tmp/bskvenv && /tmp/bskvenv/bin/pip install bsk       # once
    /tmp/bskvenv/bin/python sim/bench/basilisk_mean_elements.py basilisk /tmp/oe_states.json /tmp/oe_bsk.json
    .venv/bin/python -m sim.bench.basilisk_mean_elements compare /tmp/oe_states.json /tmp/oe_bsk.json

States: 340 km, 51.6 deg, random node and argument of latitude, e ~ 1e-4..1e-3. The "basilisk" step
imports only numpy and Basilisk.
"""
from __future__ import annotations

import json
import math
import sys

import numpy as np

MU = 3.986004418e14     # the plant's constants (sim.constants); repeated here for the Basilisk-only step
RE = 6378137.0
J2 = 1.08262668e-3


def make_states(path: str) -> None:
    from sim import orbit  # noqa: PLC0415
    rng = np.random.default_rng(7)
    out = []
    for _ in range(8):
        u, raan = rng.uniform(0, 2 * np.pi, 2)
        r, v = orbit.circular_state(340e3, np.radians(51.6), raan, u)
        v = v * (1.0 + rng.uniform(-5e-4, 5e-4)) + rng.uniform(-7.7, 7.7) * r / np.linalg.norm(r)
        out.append({"r": r.tolist(), "v": v.tolist()})
    json.dump(out, open(path, "w"))


def basilisk(states_path: str, out_path: str) -> None:
    from Basilisk.utilities import orbitalMotion as om  # noqa: PLC0415
    res = []
    for s in json.load(open(states_path)):
        oe = om.rv2elem(MU, np.array(s["r"]), np.array(s["v"]))
        oem = om.ClassicElements()
        om.clMeanOscMap(RE, J2, oe, oem, -1)              # sign -1: osculating -> mean

        def ns(o: object) -> dict[str, float]:
            e, w = o.e, o.omega                          # type: ignore[attr-defined]
            M = om.E2M(om.f2E(o.f, e), e)                # type: ignore[attr-defined]
            return {"a": o.a, "e": e, "inc": o.i, "raan": o.Omega,  # type: ignore[attr-defined]
                    "q1": e * math.cos(w), "q2": e * math.sin(w), "u": w + o.f, "lam": w + M}  # type: ignore[attr-defined]
        res.append({"osc": ns(oe), "mean": ns(oem)})
    json.dump(res, open(out_path, "w"), indent=1)


def compare(states_path: str, bsk_path: str) -> None:
    from sim import drift  # noqa: PLC0415
    S, B = json.load(open(states_path)), json.load(open(bsk_path))
    r, v = np.array([s["r"] for s in S]), np.array([s["v"] for s in S])

    def wrap(x: np.ndarray) -> np.ndarray:
        return (x + np.pi) % (2 * np.pi) - np.pi
    for lp in (True, False):
        m = drift.mean_elements(r, v, long_period=lp)
        print(f"long-period terms {'on' if lp else 'off (the drift uses this)'}: max |ours - Basilisk| of the mean")
        for name in ("a", "inc", "raan", "u", "lam", "q1", "q2", "e"):
            mine = np.asarray(getattr(m, name))
            d = mine - np.array([b["mean"][name] for b in B])
            if name in ("inc", "raan", "u", "lam"):
                d = wrap(d)
            print(f"  {name:5s} {np.max(np.abs(d)):.2e}")


if __name__ == "__main__":
    cmd = sys.argv[1] if len(sys.argv) > 1 else ""
    if cmd == "states" and len(sys.argv) == 3:
        make_states(sys.argv[2])
    elif cmd == "basilisk" and len(sys.argv) == 4:
        basilisk(sys.argv[2], sys.argv[3])
    elif cmd == "compare" and len(sys.argv) == 4:
        compare(sys.argv[2], sys.argv[3])
    else:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
