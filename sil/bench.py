"""`python -m sil bench`: where a closed-loop cycle's time goes, and timed full runs.

1. The harness alone: the runner with a null plant and a null transport.
2. The split: the scenario once, the plant and the transport behind timing proxies. Per cycle:
   plant (sensors + step), exchange (the transport's whole exchange), of which the library call
   (fsw_inproc_bus_cycle), of which the flight code (both nodes' fsw_inproc_exchange, timed inside
   the library); recording (the plant's truth and the row of the record, on recorded cycles);
   the runner's own work (the rest of the loop); then the results (CSV, derived columns, free
   motion, summary, gzip of the CAN log) once.
3. REPEAT full runs, as `python -m sil run` does them.

The proxies add ~0.1-0.2 us per call they wrap; the split's total is within that of a plain run.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from sil import runner
from sil.scenario import Scenario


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
    from sil.transport import NodeInputs  # noqa: PLC0415
    two3, q = np.zeros((2, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (2, 1))
    sample = SimpleNamespace(mag_body_T=two3, mag_valid=np.ones(2, bool), r_eci_m=two3 + [6.7e6, 0, 0],
                             v_eci_m_s=two3 + [0, 7.7e3, 0], rel_pos_m=np.zeros(3), rel_vel_m_s=np.zeros(3),
                             q_body_orb=q, rate_body_orb_rad_s=two3)
    truth = SimpleNamespace(t_s=0.0, q_body_orb=q, rate_body_orb_rad_s=two3, alpha_rad=np.zeros(2),
                            rel_pos_m=np.zeros(3), rel_vel_m_s=np.zeros(3), c1_m=0.0, dipole_applied_Am2=two3)
    outp = SimpleNamespace(counter=0, dipole_Am2=np.zeros(3), mode=3, faults=0, q_target_orb=q[0],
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
