"""A swarm of N satellites phased into along-track slots (issue 16): the scenario's [swarm] table,
slot assignment, the collision-safety check of the planned paths, and the inter-satellite link
that gives each node its ISL_SLOT frame.

The assignment is a ground (harness) function, done once on the initial state a ground station
has from tracking the deployment; it is uploaded as each node's slot_target_m. The link then
delivers each satellite's state relative to the swarm mean (sim.swarm.along_track_state) with
its latency, period, outages and noise: what a link processor forming it from the peers' GNSS
states would give. The flight code knows only those frames and its own slot.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sil import _fsw_abi as abi
from sim import swarm as S

ORDERS = ("min_time", "deploy")
ISL_STREAM = 0x15              # the link noise's stream: Generator((seed, ISL_STREAM))
MAX_SATS = abi.FSW_INPROC_BUS_NODES_MAX   # the in-library bus's static per-node arrays (the CAN node field allows 254)


class SwarmError(ValueError):
    """A bad [swarm] table; the message names the key."""


@dataclass(frozen=True)
class SwarmSpec:
    slots_m: tuple[float, ...] | None     # explicit slots (offsets from the swarm mean), or None: equal spacing
    spacing_m: float                      # equal spacing, centred on the swarm
    order: str                            # min_time: the assignment minimising the time to the last slot
    isl_period_s: float
    isl_latency_s: float
    isl_outages_s: tuple[tuple[int, float, float], ...]   # (sat 1-based or 0 = all, start, end)
    isl_sigma_dx_m: float
    isl_sigma_c1_m: float
    min_separation_m: float               # collision check of the planned paths
    slot_tol_m: float                     # metrics: within this of the slot
    drift_tol_m_per_orbit: float          # metrics: |drift| below this

    def slots(self, n: int) -> np.ndarray:
        if self.slots_m is not None:
            return np.asarray(self.slots_m, dtype=float)
        return (np.arange(n) - 0.5 * (n - 1)) * self.spacing_m

    def record(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


_KEYS: dict[str, tuple[type, Any]] = {
    "slots_m": (list, None), "spacing_m": (float, 5000.0), "order": (str, "min_time"),
    "isl_period_s": (float, 10.0), "isl_latency_s": (float, 2.0), "isl_outages_s": (list, []),
    "isl_sigma_dx_m": (float, 0.0), "isl_sigma_c1_m": (float, 0.0), "min_separation_m": (float, 100.0),
    "slot_tol_m": (float, 100.0), "drift_tol_m_per_orbit": (float, 10.0),
}


def _num(v: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise SwarmError(f"{where}: must be a finite number, got {v!r}")
    if not lo <= float(v) <= hi:
        raise SwarmError(f"{where}: must be in [{lo:g}, {hi:g}], got {v!r}")
    return float(v)


def parse_swarm(raw: Any, where: str, n_sats: int, control_period_s: float) -> SwarmSpec | None:
    """[swarm] -> SwarmSpec (None when absent). Every error names the key."""
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise SwarmError(f"{where}: must be a table, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(_KEYS))
    if unknown:
        raise SwarmError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(sorted(_KEYS))}")
    if not 2 <= n_sats <= MAX_SATS:
        raise SwarmError(f"{where}: a swarm of 2..{MAX_SATS} satellites ([plant] n_sats), got {n_sats}")
    v = {k: raw.get(k, d) for k, (_, d) in _KEYS.items()}
    slots = None
    if v["slots_m"] is not None:
        if not isinstance(v["slots_m"], list) or len(v["slots_m"]) != n_sats:
            raise SwarmError(f"{where} slots_m: a list of {n_sats} numbers ([plant] n_sats), got {v['slots_m']!r}")
        slots = tuple(_num(x, f"{where} slots_m[{j}]", -1.3e5, 1.3e5) for j, x in enumerate(v["slots_m"]))
        if abs(sum(slots)) > 1e-6 * max(1.0, max(abs(x) for x in slots)):
            raise SwarmError(f"{where} slots_m: offsets from the swarm mean must sum to 0, sum {sum(slots):g} m")
        if len(set(slots)) != len(slots):
            raise SwarmError(f"{where} slots_m: two satellites share a slot: {list(slots)}")
    spacing = _num(v["spacing_m"], f"{where} spacing_m", 1.0, 1.3e5)
    if slots is None and 0.5 * (n_sats - 1) * spacing > 1.3e5:
        raise SwarmError(f"{where} spacing_m: {n_sats} slots {spacing:g} m apart reach beyond the "
                         "ISL_SLOT range (+-131 km)")
    if v["order"] not in ORDERS:
        raise SwarmError(f"{where} order: one of {', '.join(ORDERS)}, got {v['order']!r}")
    period = _num(v["isl_period_s"], f"{where} isl_period_s", control_period_s, 3600.0)
    if abs(period / control_period_s - round(period / control_period_s)) > 1e-9:
        raise SwarmError(f"{where} isl_period_s: a whole multiple of control_period_s, got {period!r}")
    latency = _num(v["isl_latency_s"], f"{where} isl_latency_s", 0.0, 400.0)
    if abs(latency / control_period_s - round(latency / control_period_s)) > 1e-9:
        raise SwarmError(f"{where} isl_latency_s: a whole multiple of control_period_s, got {latency!r}")
    outages = []
    if not isinstance(v["isl_outages_s"], list):
        raise SwarmError(f"{where} isl_outages_s: rows [sat (0 = all), start_s, end_s], got {v['isl_outages_s']!r}")
    for j, row in enumerate(v["isl_outages_s"]):
        w = f"{where} isl_outages_s[{j}]"
        if not isinstance(row, list) or len(row) != 3:
            raise SwarmError(f"{w}: a row [sat (0 = all), start_s, end_s], got {row!r}")
        sat = _num(row[0], w + " sat", 0, n_sats)
        if sat != int(sat):
            raise SwarmError(f"{w} sat: an integer 0..{n_sats}, got {row[0]!r}")
        t0, t1 = _num(row[1], w + " start_s", 0.0, 1e9), _num(row[2], w + " end_s", 0.0, 1e9)
        if t1 <= t0:
            raise SwarmError(f"{w}: end_s must be after start_s, got {row!r}")
        outages.append((int(sat), t0, t1))
    return SwarmSpec(slots, spacing, v["order"], period, latency, tuple(outages),
                     _num(v["isl_sigma_dx_m"], f"{where} isl_sigma_dx_m", 0.0, 1e4),
                     _num(v["isl_sigma_c1_m"], f"{where} isl_sigma_c1_m", 0.0, 1e3),
                     _num(v["min_separation_m"], f"{where} min_separation_m", 0.0, 1e5),
                     _num(v["slot_tol_m"], f"{where} slot_tol_m", 0.1, 1e5),
                     _num(v["drift_tol_m_per_orbit"], f"{where} drift_tol_m_per_orbit", 0.01, 1e5))


# ------------------------------------------------------------------ assignment
def slot_times(e0_m: np.ndarray, v0_m_s: np.ndarray, slots_m: np.ndarray, a_max_m_s2: float) -> np.ndarray:
    """(n, n) bang-bang time of satellite i (state dx0_i, v0_i) to slot j."""
    e = np.asarray(e0_m, float)[:, None] - np.asarray(slots_m, float)[None, :]
    v = np.broadcast_to(np.asarray(v0_m_s, float)[:, None], e.shape)
    return S.bang_bang_time(e, v, a_max_m_s2)


def _perfect_matching(ok: np.ndarray) -> list[int] | None:
    """A perfect matching of the bipartite graph ok[i, j] (augmenting paths, iterative), or None."""
    n = ok.shape[0]
    match_slot = [-1] * n          # slot j -> satellite
    for i0 in range(n):
        prev: dict[int, tuple[int, int]] = {}      # slot -> (satellite that reached it, slot it came from)
        frontier = [(i0, -1)]
        seen: set[int] = set()
        end = -1
        while frontier and end < 0:
            nxt = []
            for i, via in frontier:
                for j in np.flatnonzero(ok[i]):
                    j = int(j)
                    if j in seen:
                        continue
                    seen.add(j)
                    prev[j] = (i, via)
                    if match_slot[j] < 0:
                        end = j
                        break
                    nxt.append((match_slot[j], j))
                if end >= 0:
                    break
            frontier = nxt
        if end < 0:
            return None
        j = end
        while j >= 0:                 # flip the path
            i, via = prev[j]
            match_slot[j] = i
            j = via
    out = [-1] * n
    for j, i in enumerate(match_slot):
        out[i] = j
    return out


def assign_slots(times_s: np.ndarray) -> list[int]:
    """slot index of each satellite minimising the time of the last one (bottleneck assignment:
    the smallest threshold with a perfect matching, by bisection over the sorted times); among those,
    the least total time by a greedy exchange (pairwise swaps that keep the bottleneck)."""
    T = np.asarray(times_s, float)
    n = T.shape[0]
    if T.shape != (n, n) or not np.all(np.isfinite(T)):
        raise ValueError(f"times_s: a finite square matrix, got shape {T.shape}")
    vals = np.unique(T)
    lo, hi = 0, vals.size - 1
    best = _perfect_matching(T <= vals[hi])
    while lo < hi:
        mid = (lo + hi) // 2
        m = _perfect_matching(T <= vals[mid])
        if m is not None:
            best, hi = m, mid
        else:
            lo = mid + 1
    best = _perfect_matching(T <= vals[lo]) or best
    assert best is not None
    cap = vals[lo]
    improved = True
    while improved:
        improved = False
        for a, b in itertools.combinations(range(n), 2):
            ja, jb = best[a], best[b]
            if T[a, jb] <= cap and T[b, ja] <= cap and T[a, jb] + T[b, ja] < T[a, ja] + T[b, jb] - 1e-9:
                best[a], best[b] = jb, ja
                improved = True
    return best


def deploy_order_assignment(e0_m: np.ndarray, v0_m_s: np.ndarray, slots_m: np.ndarray,
                            omega_rad_s: float, horizon_s: float) -> list[int]:
    """Order-preserving assignment: satellites sorted by where free drift takes them over horizon_s
    get the slots in along-track order (no overtaking if they keep that order)."""
    pred = np.asarray(e0_m, float) + np.asarray(v0_m_s, float) * horizon_s
    rank = np.argsort(np.argsort(pred, kind="stable"), kind="stable")
    order = np.argsort(np.asarray(slots_m, float), kind="stable")
    return [int(order[r]) for r in rank]


def collision_check(e0_m: np.ndarray, v0_m_s: np.ndarray, targets_m: np.ndarray, a_max_m_s2: float,
                    min_sep_m: float, n_t: int = 4000) -> dict[str, Any]:
    """Planned (bang-bang) along-track paths of every satellite to its slot: the closest approach of
    every pair after the two are first min_sep_m apart (they start metres apart at deployment), and
    the pairs that cross. safe = no pair closer than min_sep_m once separated."""
    e0 = np.asarray(e0_m, float) - np.asarray(targets_m, float)
    T = S.bang_bang_time(e0, v0_m_s, a_max_m_s2)
    t = np.linspace(0.0, float(T.max()) if T.size else 0.0, n_t)
    x = S.bang_bang_path(e0, v0_m_s, a_max_m_s2, t) + np.asarray(targets_m, float)[None, :]
    n = x.shape[1]
    worst = math.inf
    worst_pair: list[int] | None = None
    crossing = []
    for i in range(n):
        d = x[:, i + 1:] - x[:, i:i + 1]                      # (len t, n - i - 1)
        apart = np.maximum.accumulate(np.abs(d) >= min_sep_m, axis=0)
        close = np.where(apart, np.abs(d), np.inf).min(axis=0) if d.size else np.array([])
        sign = np.sign(d[-1]) if d.size else np.array([])
        for k in range(d.shape[1]):
            j = i + 1 + k
            if close[k] < worst:
                worst, worst_pair = float(close[k]), [i + 1, j + 1]
            first = np.flatnonzero(apart[:, k])
            if first.size and np.any(np.sign(d[first[0]:, k]) != sign[k]):
                crossing.append([i + 1, j + 1])
    return {"min_separation_m": None if not math.isfinite(worst) else worst, "closest_pair": worst_pair,
            "crossing_pairs": crossing, "safe": bool(worst >= min_sep_m and not crossing),
            "threshold_m": min_sep_m}


def make_safe(perm: list[int], e0_m: np.ndarray, v0_m_s: np.ndarray, slots_m: np.ndarray, a_max_m_s2: float,
              min_sep_m: float, max_swaps: int = 200) -> tuple[list[int], dict[str, Any], int]:
    """Swap the slots of crossing pairs (in one dimension two paths that cross are uncrossed by
    exchanging their destinations) while it lowers the number of crossings; returns the assignment,
    its collision check and the swaps made."""
    perm = list(perm)
    col = collision_check(e0_m, v0_m_s, slots_m[perm], a_max_m_s2, min_sep_m)
    swaps = 0
    while col["crossing_pairs"] and swaps < max_swaps:
        better = None
        for a, b in col["crossing_pairs"]:
            trial = list(perm)
            trial[a - 1], trial[b - 1] = trial[b - 1], trial[a - 1]
            c2 = collision_check(e0_m, v0_m_s, slots_m[trial], a_max_m_s2, min_sep_m)
            if len(c2["crossing_pairs"]) < len(col["crossing_pairs"]):
                better = (trial, c2)
                break
        if better is None:
            break
        perm, col = better
        swaps += 1
    return perm, col, swaps


@dataclass
class Plan:
    slots_m: np.ndarray          # (n,) slot of each satellite
    times_s: np.ndarray          # (n,) bang-bang time of each to its slot
    a_max_m_s2: float
    bound_s: float               # time of the last slot, full authority
    order: str
    collision: dict[str, Any]
    unconstrained_bound_s: float = math.nan   # the min-time assignment before the collision-safe swaps
    swaps: int = 0
    a_flown_m_s2: float = math.nan            # what the flight law plans with (auth_frac, level range)
    flown_s: float = math.nan                 # the last slot's bang-bang time at that authority


def plan(spec: SwarmSpec, e0_m: np.ndarray, v0_m_s: np.ndarray, a_max_m_s2: float, omega_rad_s: float,
         a_flown_m_s2: float | None = None) -> Plan:
    """Slots, assignment and checks from the initial state (e0, v0) relative to the swarm mean.

    a_max_m_s2: the full authority (the bound); a_flown_m_s2: what the flight law flies (the
    assignment minimises the time at it; default the full authority)."""
    n = e0_m.size
    slots = spec.slots(n)
    a_fl = a_max_m_s2 if a_flown_m_s2 is None else a_flown_m_s2
    T = slot_times(e0_m, v0_m_s, slots, a_fl)
    if spec.order == "min_time":
        perm = assign_slots(T)
    else:
        perm = deploy_order_assignment(e0_m, v0_m_s, slots, omega_rad_s, 2 * math.pi / omega_rad_s * 10)
    T_full = slot_times(e0_m, v0_m_s, slots, a_max_m_s2)
    free_bound = float(T_full[np.arange(n), perm].max())
    perm, col, swaps = make_safe(perm, e0_m, v0_m_s, slots, a_fl, spec.min_separation_m)
    mine = slots[perm]
    times = T_full[np.arange(n), perm]
    return Plan(mine, times, a_max_m_s2, float(times.max()), spec.order, col, free_bound, swaps, a_fl,
                float(T[np.arange(n), perm].max()))


# ------------------------------------------------------------------ the link
class IslLink:
    """ISL_SLOT of every node: every isl_period_s, the state measured isl_latency_s earlier (age), with
    Gaussian noise, none during an outage of that satellite (or of all: sat 0)."""

    def __init__(self, spec: SwarmSpec, n: int, dt_s: float, seed: int) -> None:
        self.spec = spec
        self.n = n
        self.every = int(round(spec.isl_period_s / dt_s))
        self.lag = int(round(spec.isl_latency_s / dt_s))
        self.dt = dt_s
        self.rng = np.random.default_rng((seed, ISL_STREAM))
        self.hist: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.sent = 0
        self.dropped = 0

    def due_measure(self, k: int) -> bool:
        """The truth state of cycle k is needed (it is sent lag cycles later)."""
        return (k + self.lag) % self.every == 0

    def measure(self, k: int, dx_m: np.ndarray, c1_m: np.ndarray) -> None:
        sp = self.spec
        dx = dx_m + (sp.isl_sigma_dx_m * self.rng.standard_normal(self.n) if sp.isl_sigma_dx_m > 0 else 0.0)
        c1 = c1_m + (sp.isl_sigma_c1_m * self.rng.standard_normal(self.n) if sp.isl_sigma_c1_m > 0 else 0.0)
        self.hist[k + self.lag] = (np.asarray(dx, float), np.asarray(c1, float))

    def frames(self, k: int, t_s: float) -> list[tuple[float, float, float] | None] | None:
        """Each node's (dx, c1, age) this cycle, or None where no frame goes; None: none at all."""
        m = self.hist.pop(k, None)
        if m is None:
            return None
        dx, c1 = m
        age = self.lag * self.dt
        out: list[tuple[float, float, float] | None] = []
        for i in range(self.n):
            if any((sat == 0 or sat == i + 1) and t0 <= t_s < t1 for sat, t0, t1 in self.spec.isl_outages_s):
                out.append(None)
                self.dropped += 1
            else:
                out.append((float(dx[i]), float(c1[i]), age))
                self.sent += 1
        return out


def orbit_mean(t_s: np.ndarray, x: np.ndarray, orbit_s: float) -> np.ndarray:
    """Trailing mean of x over one orbital period (NaN until a period is in): the slot position is a
    mean along-track position; the once-per-orbit swing of the relative eccentricity is not."""
    t = np.asarray(t_s, float)
    x = np.asarray(x, float)
    out = np.full(x.shape, np.nan)
    if t.size < 3:
        return out
    dt = float(np.median(np.diff(t)))
    w = int(round(orbit_s / dt))
    if w < 1 or x.size <= w:
        return out
    c = np.concatenate([[0.0], np.cumsum(x)])
    out[w:] = (c[w + 1:] - c[1:-w]) / w
    return out


def closest_approach(ts: Mapping[str, np.ndarray], n: int) -> dict[str, Any] | None:
    """The smallest true distance between any two satellites over the recorded rows (ECI positions
    r{i}_eci_*): the collision check plans along-track centres, which ignores each satellite's
    relative ellipse (0.5 m/s of ejection is ~870 m of along-track swing), so the truth is reported
    beside it. Sampled at the record interval: a lower distance between two rows is possible."""
    cols = [[f"r{i}_eci_{a}_m" for a in "xyz"] for i in range(1, n + 1)]
    if any(k not in ts for c in cols for k in c):
        return None
    R = np.stack([np.column_stack([ts[k] for k in c]) for c in cols], axis=1)    # (rows, n, 3)
    ok = np.all(np.isfinite(R), axis=(1, 2))
    if not ok.any():
        return None
    R = R[ok]
    i, j = np.triu_indices(n, 1)
    d = np.linalg.norm(R[:, i] - R[:, j], axis=2)                                   # (rows, pairs)
    row, pair = np.unravel_index(int(np.argmin(d)), d.shape)
    t = np.asarray(ts["t_s"])[ok]
    return {"distance_m": float(d[row, pair]), "pair": [int(i[pair]) + 1, int(j[pair]) + 1],
            "t_h": float(t[row]) / 3600.0,
            "sample_interval_s": float(np.median(np.diff(t))) if t.size > 1 else None,
            "definition": "min over recorded rows and pairs of |r_i - r_j| (truth, ECI)"}


def swarm_metrics(ts: Mapping[str, np.ndarray], n: int, spec: SwarmSpec, orbit_s: float,
                  bound_s: float) -> dict[str, Any]:
    """Per satellite: the first time after which it stays within slot_tol_m of its slot (the orbit mean
    of its along-track offset, orbit_mean) with |drift| < drift_tol (drift = -6 pi c1 per orbit, truth),
    the final mean error, drift and once-per-orbit swing; the last one's time against bound_h."""
    from sil.results import converged_time  # noqa: PLC0415
    t = ts["t_s"]
    sats: dict[str, Any] = {}
    reached = []
    for i in range(1, n + 1):
        fin_rows = np.isfinite(ts[f"dx{i}_m"])
        err = np.full(t.shape, np.nan)
        err[fin_rows] = orbit_mean(t[fin_rows], ts[f"dx{i}_m"][fin_rows], orbit_s) - ts[f"slot{i}_m"][fin_rows]
        swing = ts[f"dx{i}_m"] - ts[f"slot{i}_m"] - err
        drift = -6.0 * math.pi * ts[f"c1s{i}_m"]
        ok = (np.abs(err) < spec.slot_tol_m) & (np.abs(drift) < spec.drift_tol_m_per_orbit)
        tc = converged_time(t, np.where(ok, 0.0, 1.0), 0.5)
        fin = np.isfinite(err)
        sats[f"sat{i}"] = {"slot_m": float(ts[f"slot{i}_m"][fin][-1]) if fin.any() else None,
                           "reached_h": None if tc is None else tc / 3600.0,
                           "final_err_m": float(err[fin][-1]) if fin.any() else None,
                           "final_drift_m_per_orbit": float(drift[fin][-1]) if fin.any() else None,
                           "max_abs_err_after_reached_m": (float(np.nanmax(np.abs(err[t >= tc])))
                                                           if tc is not None else None),
                           "swing_last_orbit_m": (float(np.nanmax(np.abs(swing[t >= t[-1] - orbit_s])))
                                                  if fin.any() else None)}
        reached.append(tc)
    last = None if any(r is None for r in reached) else max(reached) / 3600.0   # type: ignore[type-var]
    return {"n_sats": n, "sats": sats, "all_reached_h": last, "bound_h": bound_s / 3600.0,
            "closest_approach": closest_approach(ts, n),
            "ratio_to_bound": None if last is None or bound_s <= 0 else last / (bound_s / 3600.0),
            "slot_tol_m": spec.slot_tol_m, "drift_tol_m_per_orbit": spec.drift_tol_m_per_orbit,
            "orbit_s": orbit_s,
            "definition": "reached_h: first time after which the orbit mean of the along-track offset from "
                          "the swarm mean (trailing one-orbit average of dxN_m) stays within slot_tol_m of "
                          "the slot and |-6 pi c1sN_m| < drift_tol_m_per_orbit for the rest of the run; "
                          "swing: the once-per-orbit along-track oscillation about that mean"}
