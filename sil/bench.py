"""Benchmarks of the harness.

`python -m sil bench` (main): where a closed-loop cycle's time goes, and timed full runs:

1. The harness alone: the runner with a null plant and a null transport.
2. The split: the scenario once, the plant and the transport behind timing proxies. Per cycle:
   plant (sensors + step), exchange (the transport's whole exchange), of which the library call
   (fsw_inproc_bus_cycle), of which the flight code (both nodes' fsw_inproc_exchange, timed inside
   the library); recording (the plant's truth and the row of the record, on recorded cycles);
   the runner's own work (the rest of the loop); then the results (CSV, derived columns, free
   motion, summary, gzip of the CAN log) once.
3. REPEAT full runs, as `python -m sil run` does them.

The proxies add ~0.1-0.2 us per call they wrap; the split's total is within that of a plain run.

`python -m sil.bench transport --transport inproc|inproc-bus|vcan [--cycles N] [--no-attitude]`
(transport_bench, `make bench-can`): one transport alone on the synthetic inputs (sil/synthetic.py):
wall and CPU time per exchange, the TICK-only floor, the flight code's share, and over vcan the
round trip TICK -> replies read from the candump log's kernel timestamps.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import can
import numpy as np

from sil import _fsw_abi as abi
from sil import runner
from sil.can_defs import load_defs
from sil.fswlib import FswLib, InprocNode
from sil.scenario import Scenario
from sil.synthetic import synthetic_inputs
from sil.transport import INPROC_LIB, NodeInputs, NodeOutputs, _Frames, open_transport


@dataclass
class Split:
    """Seconds spent in each part of a closed-loop run (sums over its cycles)."""
    n_cycles: int
    loop_s: float = 0.0                 # first to last cycle (summary wall_s)
    plant_s: float = 0.0                # sensors() + step()
    truth_s: float = 0.0                # truth(), for the record
    exchange_s: float = 0.0             # transport.exchange()
    library_s: float | None = None      # fsw_inproc_bus_cycle (inproc only)
    flight_s: float | None = None       # the nodes inside it (inproc only)
    record_row_s: float = 0.0           # runner._record_row, estimated from a timed replay
    results_s: float = 0.0              # after the loop: files, derived columns, gzip
    counts: dict[str, int] = field(default_factory=dict)

    @property
    def recording_s(self) -> float:
        return self.truth_s + self.record_row_s

    @property
    def runner_s(self) -> float:
        return self.loop_s - self.plant_s - self.exchange_s - self.recording_s


class _TimedPlant:
    def __init__(self, plant: Any, split: Split) -> None:
        self._p, self._s = plant, split
        self.last_truth: Any = None

    def sensors(self) -> Any:
        t = time.perf_counter()
        r = self._p.sensors()
        self._s.plant_s += time.perf_counter() - t
        return r

    def step(self, dipole: Any, dt: float) -> None:
        t = time.perf_counter()
        self._p.step(dipole, dt)
        self._s.plant_s += time.perf_counter() - t

    def truth(self) -> Any:
        t = time.perf_counter()
        r = self._p.truth()
        self._s.truth_s += time.perf_counter() - t
        self.last_truth = r
        return r

    def __getattr__(self, name: str) -> Any:
        return getattr(self._p, name)


class _TimedTransport:
    def __init__(self, tr: Any, split: Split) -> None:
        self._tr, self._s = tr, split
        self.last_outs: Any = None
        d = getattr(tr, "_direct", None)            # the in-library bus: time its call and its nodes
        self._direct = d
        if d is not None:
            d.io.timing = 1
            d.io.node_ns = 0
            call = d.cycle

            def timed(*a: Any) -> int:
                t = time.perf_counter()
                rc = call(*a)
                split.library_s = (split.library_s or 0.0) + time.perf_counter() - t
                return int(rc)
            d.cycle = timed
            split.library_s = 0.0

    def __enter__(self) -> _TimedTransport:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._direct is not None:
            self._s.flight_s = self._direct.io.node_ns * 1e-9
        self._tr.close()

    def exchange(self, counter: int, t_s: float, inputs: Any) -> Any:
        t = time.perf_counter()
        r = self._tr.exchange(counter, t_s, inputs)
        self._s.exchange_s += time.perf_counter() - t
        self.last_outs = r
        return r

    def __getattr__(self, name: str) -> Any:
        return getattr(self._tr, name)


def split_run(scn: Scenario, out: Path, transport: str = "inproc") -> Split:
    """One run of scn with every part timed (figures off)."""
    sp = Split(scn.n_cycles)
    box: dict[str, Any] = {}

    def plant_factory(s: Scenario) -> tuple[Any, Any]:
        cfg, p = runner.default_plant_factory(s)
        box["plant"] = _TimedPlant(p, sp)
        return cfg, box["plant"]

    def transport_factory(kind: str, cfgs: list[dict[str, float]], log: Path, **kw: Any) -> Any:
        box["tr"] = _TimedTransport(runner.default_transport_factory(kind, cfgs, log, **kw), sp)
        return box["tr"]

    t0 = time.perf_counter()
    res = runner.run(scn, out, transport, progress=False, figures=False, force=True, plant_factory=plant_factory,
                     transport_factory=transport_factory)
    total = time.perf_counter() - t0
    sp.loop_s = float(res.summary["wall_s"])
    sp.results_s = total - sp.loop_s
    sp.counts = {"rows": (scn.n_cycles - 1) // scn.record_every + 2}
    # the record's rows: replay the last one (real truth and outputs) and scale by the row count
    tru, outs = box["plant"].last_truth, box["tr"].last_outs
    if tru is not None:
        from sil import results as R  # noqa: PLC0415
        rec = R.Record(1)
        row, dip, misses = rec.next_row(), np.zeros((2, 3)), [0, 0]
        n = 2000
        t = time.perf_counter()
        for _ in range(n):
            runner._record_row(row, R.COL, 0.0, tru, outs, dip, misses)
        sp.record_row_s = (time.perf_counter() - t) / n * sp.counts["rows"]
    return sp


def print_split(name: str, scn: Scenario, sp: Split, transport: str) -> None:
    n = sp.n_cycles

    def us(x: float | None) -> str:
        return "    n/a" if x is None else f"{1e6 * x / n:7.1f}"
    print(f"per cycle, {name} ({scn.duration_s / 3600:g} h, {n} cycles, transport {transport}, "
          f"a row every {scn.record_every} cycles):")
    print(f"  plant (sensors + step)                  {us(sp.plant_s)} us")
    print(f"  exchange                                {us(sp.exchange_s)} us")
    if sp.library_s is not None:
        py = sp.exchange_s - sp.library_s
        print(f"    Python side (inputs, outputs, log)    {us(py)} us")
        print(f"    library call (fsw_inproc_bus_cycle)   {us(sp.library_s)} us")
        if sp.flight_s is not None:
            print(f"      flight code (both nodes)            {us(sp.flight_s)} us")
            print(f"      in-library bus (frames, log lines)  {us(sp.library_s - sp.flight_s)} us")
    print(f"  recording (truth + row)                 {us(sp.recording_s)} us")
    print(f"  runner (the rest of the loop)           {us(sp.runner_s)} us")
    print(f"  closed loop                             {us(sp.loop_s)} us = {sp.loop_s:.2f} s "
          f"(x{scn.duration_s / sp.loop_s:.0f})")
    print(f"then once: results (derived columns, CSVs, summary, gzip of the CAN log) {sp.results_s:.2f} s")


def harness_only(scn: Scenario, out: Path) -> float:
    """Seconds of the runner with a null plant and transport (its own per-cycle cost)."""
    two3, q = np.zeros((2, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (2, 1))
    sample = SimpleNamespace(mag_body_T=two3, mag_valid=np.ones(2, bool), r_eci_m=two3 + [6.7e6, 0, 0],
                             v_eci_m_s=two3 + [0, 7.7e3, 0], rel_pos_m=np.zeros(3), rel_vel_m_s=np.zeros(3),
                             q_body_orb=q, rate_body_orb_rad_s=two3)
    truth = SimpleNamespace(t_s=0.0, q_body_orb=q, rate_body_orb_rad_s=two3, alpha_rad=np.zeros(2),
                            rel_pos_m=np.zeros(3), rel_vel_m_s=np.zeros(3), c1_m=0.0, dipole_applied_Am2=two3)
    outp = NodeOutputs(counter=0, dipole_Am2=np.zeros(3), mode=3, faults=0, q_target_orb=q[0],
                       q_est_orb=q[0], rate_est_rad_s=np.zeros(3), alpha_req_rad=0.0, alpha_est_rad=0.0,
                       c1_m=0.0, u_req_m_s2=0.0, ekf_status=0, ekf_sigma_att_rad=0.0)

    class NullPlant:
        def sensors(self) -> Any:
            return sample

        def truth(self) -> Any:
            return truth

        def step(self, dipole: Any, dt: float) -> None:
            pass

    class NullTransport:
        name = "null"

        def __enter__(self) -> Any:
            return self

        def __exit__(self, *a: Any) -> None:
            pass

        def exchange(self, counter: int, t_s: float, inputs: Any) -> Any:
            return [outp, outp]

        def stats(self) -> dict[str, Any]:
            return {}

    r = runner.run(scn, out, "inproc", progress=False, figures=False, force=True,
                   plant_factory=lambda s: (SimpleNamespace(), NullPlant()),
                   transport_factory=lambda k, c, p, **kw: NullTransport(), node_inputs_cls=NodeInputs,
                   free_motion=None)
    return float(r.summary["wall_s"])


def main(scn: Scenario, name: str, out: Path, transport: str, repeat: int) -> int:
    n = scn.n_cycles
    w = harness_only(scn, out / "null")
    print(f"harness only (null plant and transport): {w:.3f} s for {n} cycles = {w / n * 1e6:.1f} us/cycle")
    kind = runner.resolve_transport(transport)
    print_split(name, scn, split_run(scn, out / "split", kind), kind)
    for i in range(repeat):
        t0 = time.perf_counter()
        res = runner.run(scn, out / "run", kind, progress=False, force=True)
        total = time.perf_counter() - t0
        s = res.summary
        print(f"run {i + 1}: {s['sim_hours']:.1f} h {s['transport']}: closed loop {s['wall_s']:.2f} s "
              f"(x{s['realtime_factor']:.0f}, {s['wall_s'] / n * 1e6:.0f} us/cycle), with results and figures "
              f"{total:.2f} s")
    return 0


# ====================================================================== one transport alone
def transport_bench(argv: list[str] | None = None) -> int:
    """python -m sil.bench transport --transport inproc|inproc-bus|vcan [--cycles N]: per-cycle cost and frame
    round trip. Prints wall and CPU time per exchange, and, from the candump log, the time from each
    TICK leaving the harness to the first and the last reply frame received."""
    ap = argparse.ArgumentParser(prog="python -m sil.bench transport")
    ap.add_argument("--transport", choices=("inproc", "inproc-bus", "vcan"), required=True)
    ap.add_argument("--cycles", type=int, default=None, help="default 20000 inproc, 1000 vcan")
    ap.add_argument("--no-attitude", action="store_true", help="no ATT frames (EKF mode)")
    a = ap.parse_args(argv)
    n = a.cycles or (1000 if a.transport == "vcan" else 20000)
    seq = synthetic_inputs(min(n, 2000), np.random.default_rng(1), attitude=not a.no_attitude)
    cfg = [{"att_source": 0.0 if not a.no_attitude else 1.0}, {"att_source": 0.0 if not a.no_attitude else 1.0}]
    with tempfile.TemporaryDirectory() as d:
        log = Path(d) / "bench.log"
        with open_transport(a.transport, cfg, log) as tr:
            for k in range(20):       # warm-up: imports, caches, first cycles
                tr.exchange(k, float(k), seq[k % len(seq)][2])
            w0, c0 = time.perf_counter(), time.process_time()
            for k in range(20, 20 + n):
                tr.exchange(k, float(k), seq[k % len(seq)][2])
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            st = tr.stats()
            # the protocol's minimum: a TICK alone out, every node's six replies back
            bare = [NodeInputs(mag_body_T=i.mag_body_T, mag_new=False, r_eci_m=i.r_eci_m, v_eci_m_s=i.v_eci_m_s,
                               gnss_new=False, rel_pos_m=i.rel_pos_m, rel_vel_m_s=i.rel_vel_m_s, rel_new=False)
                    for i in seq[0][2]]
            m = min(n, 2000)
            w1 = time.perf_counter()
            for k in range(20 + n, 20 + n + m):
                tr.exchange(k, float(k), bare)
            tick_only = (time.perf_counter() - w1) / m
        rtt_first, rtt_last = _round_trips(log)
    lib_us = _bench_library(seq, cfg, n) if a.transport != "vcan" else None
    frames = (st["tx"] + st["rx"]) / (n + 20)   # stats taken before the TICK-only cycles
    print(f"transport {a.transport}: {n} cycles, 2 nodes, {frames:.1f} frames/cycle "
          f"({'with' if not a.no_attitude else 'without'} attitude frames)")
    print(f"  per cycle: wall {1e6 * wall / n:.0f} us, harness CPU {1e6 * cpu / n:.0f} us "
          f"(12 h at 1 Hz = 43,200 cycles: {43200 * wall / n:.1f} s wall)")
    print(f"  TICK-only exchange (1 frame out, {6 * len(cfg)} back): wall {1e6 * tick_only:.0f} us per cycle")
    if lib_us is not None:
        rest = ("the in-library bus (encoding, filter, decoding, candump lines) and the Python around one "
                "foreign call" if a.transport == "inproc" else
                "Python: encoding, python-can virtual bus, decoding, candump log")
        print(f"  of which the flight code behind ctypes (fsw_inproc_exchange, both nodes, frames pre-packed): "
              f"{lib_us:.0f} us; the rest is {rest}")
    if rtt_first.size:
        print(f"  round trip TICK -> first reply frame: median {1e6 * np.median(rtt_first):.0f} us, "
              f"p95 {1e6 * np.percentile(rtt_first, 95):.0f} us; -> last reply frame: median "
              f"{1e6 * np.median(rtt_last):.0f} us, p95 {1e6 * np.percentile(rtt_last, 95):.0f} us")
    print(f"  missed ticks {st['missed_ticks']}, bad {st['bad']}, late {st['late']}")
    return 0


def _bench_library(seq: list[tuple[int, float, list[NodeInputs]]], cfg: list[dict[str, float]], n: int) -> float:
    """CPU microseconds per cycle of the two nodes' fsw_inproc_exchange calls alone."""
    lib = FswLib(INPROC_LIB)
    nodes = [InprocNode(lib, i + 1, c) for i, c in enumerate(cfg)]
    fr = _Frames(load_defs())
    FRAME_SIZE, FRAME_STRUCT = abi.FSW_CAN_FRAME_SIZE, abi.FSW_CAN_FRAME_STRUCT
    packed = []
    for k, t, ins in seq:
        per = []
        for j, inp in enumerate(ins):
            out: list[tuple[int, bytes]] = []
            fr.inputs(j + 1, k, inp, out)
            fr.tick_frame(k, t, out)
            buf = bytearray(FRAME_SIZE * len(out))
            for i, (aid, data) in enumerate(out):
                FRAME_STRUCT.pack_into(buf, i * FRAME_SIZE, aid, abi.FSW_CAN_DLC, abi.FSW_CAN_FRAME_EXT, data)
            per.append((bytes(buf), len(out)))
        packed.append(per)
    c0 = time.process_time()
    for k in range(n):
        for node, (buf, cnt) in zip(nodes, packed[k % len(packed)]):
            node.exchange(buf, cnt)
    us = 1e6 * (time.process_time() - c0) / n
    for node in nodes:
        node.close()
    return us


def _round_trips(log: Path) -> tuple[np.ndarray, np.ndarray]:
    """From a candump log with wall-clock timestamps: per TICK, time to the first/last reply frame."""
    first: list[float] = []
    last: list[float] = []
    t_tick = None
    t_first = t_last = None
    tick_id = abi.FSW_CAN_ID_TICK
    with can.LogReader(str(log)) as rd:
        for m in rd:
            if m.arbitration_id == tick_id and not m.is_rx:
                if t_tick is not None and t_first is not None:
                    first.append(t_first - t_tick)
                    last.append(t_last - t_tick)
                t_tick, t_first, t_last = m.timestamp, None, None
            elif m.is_rx and t_tick is not None:
                t_first = m.timestamp if t_first is None else t_first
                t_last = m.timestamp
    if t_tick is not None and t_first is not None:
        first.append(t_first - t_tick)
        last.append(t_last - t_tick)
    a, b = np.array(first), np.array(last)
    if a.size and not np.any(a > 0):   # inproc logs carry mission time: no round trip to read
        return np.array([]), np.array([])
    return a, b


if __name__ == "__main__":
    if len(sys.argv) >= 2 and sys.argv[1] == "transport":
        sys.exit(transport_bench(sys.argv[2:]))
    print("usage: python -m sil.bench transport --transport inproc|inproc-bus|vcan [--cycles N] [--no-attitude]\n"
          "       (the closed-loop benchmark is python -m sil bench)", file=sys.stderr)
    sys.exit(2)
