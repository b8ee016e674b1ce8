"""Fault injection: the scenario's [faults] table, deterministic from the run seed.

Faults act where they would in orbit:
- on the bus (both transports, sil/transport.py calls FaultInjector.bus_tx / bus_rx): frames from the
  harness (sensor frames, TICK) lost with a Gilbert-Elliott burst model, corrupted with the CRC catching
  it (the receiver's controller drops the frame and counts a bus error) or not (payload bits flipped,
  the frame is delivered: a stress test); a node's reply lost, late (it arrives after the harness's
  deadline, i.e. during the next cycle) or duplicated; a babbling device that floods the bus with one
  identifier, which by CAN arbitration starves every frame of a higher identifier (lower priority);
- on a node: reset (state lost, restart in DETUMBLE) or death (silent from then on);
- on the sensors (the runner, FaultInjector.sensors): magnetometer stuck, spikes, one axis dead; GNSS
  outages (no GNSS frames, and no relative state, which needs both receivers);
- on the torquers (the runner, FaultInjector.actuators): one axis stuck at a dipole or dead (zero).

Every fault draws from its own child of one Generator seeded with (run seed, FAULT_STREAM), so the
plant's random streams, and a run without [faults], are exactly as they were. What was injected is
counted and recorded in summary.json ("faults").
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sil import _fsw_abi as abi
from sil.tables import checked_table

FAULT_STREAM = 0xFA017        # second word of the injector's seed: independent of the plant's streams

Frame = tuple[int, bytes]     # (29-bit arbitration id, 8-byte payload)


class FaultSpecError(ValueError):
    """A [faults] value is unusable; the message names the key and the bad row."""


# key -> (kind, doc). kinds: prob = probability in [0, 1]; ge1 = number >= 1; rows:<fields> = list of rows
FAULT_KEYS: dict[str, tuple[str, str]] = {
    "frame_loss_prob": ("prob", "share of harness->node frames lost (stationary rate of the burst model)"),
    "frame_loss_burst": ("ge1", "mean length of a loss burst, frames (up to 1/(1 - p), e.g. 1: independent losses)"),
    "reply_loss_prob": ("prob", "share of node->harness frames lost"),
    "late_reply_prob": ("prob", "chance a node's reply to a tick arrives only during the next cycle"),
    "duplicate_reply_prob": ("prob", "chance a node's reply frames arrive twice"),
    "corrupt_caught_prob": ("prob", "share of frames corrupted with the CRC catching it: dropped, bus error counted"),
    "corrupt_uncaught_prob": ("prob", "share of harness->node frames with payload bits flipped and a valid CRC"),
    "node_reset": ("rows:node,t_s", "node restarts (state lost) at t_s"),
    "node_dead": ("rows:node,t_s", "node silent from t_s on"),
    "babble": ("rows:node,start_s,end_s", "node floods the bus with its top-priority reply identifier"),
    "mag_stuck": ("rows:sat,start_s,end_s", "magnetometer repeats its last reading"),
    "mag_spike": ("rows:sat,t_s,amplitude_T", "one reading gets amplitude_T added on a random axis"),
    "mag_axis_dead": ("rows:sat,axis,start_s", "that magnetometer axis reads 0 from start_s"),
    "torquer_stuck": ("rows:sat,axis,start_s,dipole_Am2", "that torquer axis holds dipole_Am2 from start_s"),
    "torquer_dead": ("rows:sat,axis,start_s", "that torquer axis gives no dipole from start_s"),
    "gnss_outage": ("rows:sat,start_s,end_s", "no GNSS fix (and no relative state) in [start_s, end_s)"),
}


@dataclass(frozen=True)
class FaultSpec:
    """The parsed [faults] table (every key present; rows as tuples)."""
    values: Mapping[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        return self.values[key]

    @property
    def active(self) -> bool:
        return bool(self.record())

    def record(self) -> dict[str, Any]:
        return {k: (list(map(list, v)) if isinstance(v, tuple) else v) for k, v in self.values.items()
                if (k == "frame_loss_burst" and v != 1.0) or (k != "frame_loss_burst" and v)}


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def parse_faults(raw: Any, where: str, n_sats: int = 2) -> FaultSpec:
    """Validate [faults]: every error names the key (and row)."""
    raw = checked_table(raw, where, FAULT_KEYS, FaultSpecError)
    out: dict[str, Any] = {}
    for key, (kind, _doc) in FAULT_KEYS.items():
        w = f"{where} {key}"
        if kind == "prob":
            v = raw.get(key, 0.0)
            if not _num(v) or not 0.0 <= float(v) <= 1.0:
                raise FaultSpecError(f"{w}: a probability in [0, 1], got {v!r}")
            out[key] = float(v)
        elif kind == "ge1":
            v = raw.get(key, 1.0)
            if not _num(v) or float(v) < 1.0:
                raise FaultSpecError(f"{w}: a number >= 1 (frames), got {v!r}")
            out[key] = float(v)
        else:
            names = kind.split(":")[1].split(",")
            rows = raw.get(key, [])
            if not isinstance(rows, (list, tuple)):
                raise FaultSpecError(f"{w}: a list of rows [{', '.join(names)}], got {rows!r}")
            parsed = []
            for i, row in enumerate(rows):
                rw = f"{w} row {i + 1} {row!r}"
                if not isinstance(row, (list, tuple)) or len(row) != len(names) or not all(_num(x) for x in row):
                    raise FaultSpecError(f"{rw}: expected {len(names)} numbers [{', '.join(names)}]")
                vals = dict(zip(names, (float(x) for x in row)))
                for who in ("node", "sat"):
                    if who in vals and (vals[who] != int(vals[who]) or not 1 <= vals[who] <= n_sats):
                        raise FaultSpecError(f"{rw}: {who} must be 1..{n_sats}")
                if "axis" in vals and vals["axis"] not in (0.0, 1.0, 2.0):
                    raise FaultSpecError(f"{rw}: axis must be 0, 1 or 2 (x, y, z)")
                for tk in ("t_s", "start_s", "end_s"):
                    if tk in vals and vals[tk] < 0.0:
                        raise FaultSpecError(f"{rw}: {tk} must be >= 0")
                if "end_s" in vals and not vals["end_s"] > vals["start_s"]:
                    raise FaultSpecError(f"{rw}: end_s must be > start_s")
                if "dipole_Am2" in vals and abs(vals["dipole_Am2"]) > 10.0:
                    raise FaultSpecError(f"{rw}: |dipole_Am2| must be <= 10")
                if "amplitude_T" in vals and abs(vals["amplitude_T"]) > 1e-3:
                    raise FaultSpecError(f"{rw}: |amplitude_T| must be <= 1e-3")
                parsed.append(tuple(int(vals[n]) if n in ("node", "sat", "axis") else vals[n] for n in names))
            out[key] = tuple(parsed)
    if out["frame_loss_burst"] > 1.0 and out["frame_loss_prob"] == 0.0:
        raise FaultSpecError(f"{where} frame_loss_burst: set with frame_loss_prob = 0 (no losses to group)")
    return FaultSpec(out)


class FaultInjector:
    """Applies a FaultSpec, cycle by cycle; counts what it did (stats())."""

    def __init__(self, spec: FaultSpec, seed: int, n_nodes: int, dt_s: float) -> None:
        self.spec = spec
        self.n = n_nodes
        self.dt = float(dt_s)
        ss = np.random.default_rng([int(seed), FAULT_STREAM])
        (self._r_loss, self._r_reply, self._r_late, self._r_dup, self._r_crc, self._r_flip,
         self._r_spike) = ss.spawn(7)
        p, L = spec["frame_loss_prob"], spec["frame_loss_burst"]
        # Gilbert-Elliott with every frame lost in the bad state and none in the good one: P(bad -> good)
        # = 1/L sets the mean burst, P(good -> bad) the stationary loss rate p = g2b / (g2b + b2g).
        # L = 1/(1 - p) makes g2b = p = 1 - b2g, independent losses, the shortest mean burst there is.
        if p >= 1.0:
            self._b2g, self._g2b = 0.0, 1.0
        else:
            self._b2g = 1.0 / max(L, 1.0 / (1.0 - p))
            self._g2b = p * self._b2g / (1.0 - p)
        self._bad = False
        self._late: list[list[Frame]] = [[] for _ in range(n_nodes)]
        self._mag_last: list[np.ndarray | None] = [None] * n_nodes
        self.counts = {k: 0 for k in ("frames_lost", "replies_lost", "replies_late", "replies_duplicated",
                                      "crc_errors", "frames_corrupted_uncaught", "babble_frames",
                                      "frames_starved", "node_resets", "mag_stuck_samples", "mag_spikes",
                                      "mag_axis_dead_samples", "gnss_outage_cycles", "torquer_faulty_cycles")}
        self._spikes_done: set[tuple[int, float]] = set()
        # nodes whose traffic the bus faults touched this cycle: their silence is the fault's, not a hang
        self._touched = [False] * n_nodes

    # ---------------------------------------------------------------- node lifecycle
    def resets_at(self, t_s: float) -> list[int]:
        """Node indices (0-based) to restart before this cycle's frames."""
        out = [n - 1 for n, t in self.spec["node_reset"] if t <= t_s < t + self.dt]
        self.counts["node_resets"] += len(out)
        return out

    def dead(self, node_index: int, t_s: float) -> bool:
        return any(n - 1 == node_index and t_s >= t for n, t in self.spec["node_dead"])

    def babbling(self, t_s: float) -> list[int]:
        return [n - 1 for n, a, b in self.spec["babble"] if a <= t_s < b]

    def expected_silent(self, node_index: int, t_s: float) -> bool:
        """The node's silence this cycle is the injected fault's doing (dead, babbling instead of answering,
        or its tick, sensor frames or reply lost, corrupted, starved or delayed on the bus)."""
        return self.dead(node_index, t_s) or node_index in self.babbling(t_s) or self._touched[node_index]

    def _touch(self, aid: int) -> None:
        node = aid & abi.FSW_CAN_ID_NODE_MASK
        if node == 0:
            self._touched = [True] * self.n
        elif node <= self.n:
            self._touched[node - 1] = True

    # ---------------------------------------------------------------- the bus
    def bus_tx(self, t_s: float, frames: list[Frame], starve_above: int | None) -> list[Frame]:
        """Harness -> node frames as they reach the nodes' controllers."""
        out: list[Frame] = []
        self._touched = [False] * self.n                 # a new cycle
        p_crc, p_flip = self.spec["corrupt_caught_prob"], self.spec["corrupt_uncaught_prob"]
        for aid, data in frames:
            if starve_above is not None and aid > starve_above:
                self.counts["frames_starved"] += 1
                self._touch(aid)
                continue
            if self._lost():
                self.counts["frames_lost"] += 1
                self._touch(aid)
                continue
            if p_crc and self._r_crc.random() < p_crc:
                self.counts["crc_errors"] += 1
                self._touch(aid)
                continue
            if p_flip and self._r_flip.random() < p_flip:
                data = self._flip(data)
                self.counts["frames_corrupted_uncaught"] += 1
                self._touch(aid)
            out.append((aid, data))
        return out

    def bus_rx(self, node_index: int, frames: list[Frame], starve_above: int | None) -> list[Frame]:
        """One node's reply frames for this cycle -> what the harness receives now (earlier late ones first)."""
        held, self._late[node_index] = self._late[node_index], []
        if self.spec["late_reply_prob"] and frames and self._r_late.random() < self.spec["late_reply_prob"]:
            self._late[node_index] = frames
            self.counts["replies_late"] += 1
            self._touched[node_index] = True
            frames = []
        out = list(held)
        p_loss, p_crc = self.spec["reply_loss_prob"], self.spec["corrupt_caught_prob"]
        for aid, data in frames:
            if starve_above is not None and aid > starve_above:
                self.counts["frames_starved"] += 1
                self._touched[node_index] = True
                continue
            if p_loss and self._r_reply.random() < p_loss:
                self.counts["replies_lost"] += 1
                self._touched[node_index] = True
                continue
            if p_crc and self._r_crc.random() < p_crc:
                self.counts["crc_errors"] += 1
                self._touched[node_index] = True
                continue
            out.append((aid, data))
        if self.spec["duplicate_reply_prob"] and frames and self._r_dup.random() < self.spec["duplicate_reply_prob"]:
            out += frames
            self.counts["replies_duplicated"] += 1
        return out

    def _lost(self) -> bool:
        if self._g2b == 0.0:
            return False
        r = self._r_loss.random()
        self._bad = (r < self._g2b) if not self._bad else not (r < self._b2g)
        return self._bad

    def _flip(self, data: bytes) -> bytes:
        b = bytearray(data)
        for _ in range(1 + int(self._r_flip.integers(0, 3))):    # 1..3 bit errors
            bit = int(self._r_flip.integers(0, 8 * len(b)))
            b[bit // 8] ^= 1 << (bit % 8)
        return bytes(b)

    # ---------------------------------------------------------------- sensors and actuators
    def sensors(self, t_s: float, inputs: Sequence[Any]) -> None:
        """Modify this cycle's NodeInputs in place (what the faulty sensors deliver)."""
        for i, inp in enumerate(inputs):
            sat = i + 1
            b = np.array(inp.mag_body_T, dtype=float)
            stuck = any(s == sat and a <= t_s < e for s, a, e in self.spec["mag_stuck"])
            if stuck and self._mag_last[i] is not None:
                b = self._mag_last[i].copy()
                self.counts["mag_stuck_samples"] += 1
            elif inp.mag_new:
                self._mag_last[i] = b.copy()
            for s, t, amp in self.spec["mag_spike"]:
                if s == sat and t <= t_s < t + self.dt and (s, t) not in self._spikes_done:
                    self._spikes_done.add((s, t))
                    b[int(self._r_spike.integers(0, 3))] += amp
                    self.counts["mag_spikes"] += 1
            for s, ax, a in self.spec["mag_axis_dead"]:
                if s == sat and t_s >= a:
                    b[ax] = 0.0
                    self.counts["mag_axis_dead_samples"] += 1
            inp.mag_body_T = b
        out = [any(s == i + 1 and a <= t_s < e for s, a, e in self.spec["gnss_outage"]) for i in range(len(inputs))]
        if any(out):
            for i, inp in enumerate(inputs):
                if out[i]:
                    inp.gnss_new = False
                    self.counts["gnss_outage_cycles"] += 1
                inp.rel_new = False                    # the relative solution needs both receivers

    def actuators(self, t_s: float, dipole_Am2: np.ndarray) -> None:
        """Modify the dipoles the plant receives (n, 3) in place: what faulty torquers produce."""
        hit = False
        for s, ax, a, m in self.spec["torquer_stuck"]:
            if t_s >= a:
                dipole_Am2[s - 1, ax] = m
                hit = True
        for s, ax, a in self.spec["torquer_dead"]:
            if t_s >= a:
                dipole_Am2[s - 1, ax] = 0.0
                hit = True
        self.counts["torquer_faulty_cycles"] += int(hit)

    def stats(self) -> dict[str, int]:
        return dict(self.counts)
