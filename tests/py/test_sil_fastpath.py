"""The in-library bus ("inproc", fsw_inproc_bus_cycle) against python-can's virtual bus ("inproc-bus"):
the same frames on the bus, the same candump log and the same timeseries.csv, byte for byte."""
from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from sil import runner
from sil import scenario as S
from sil.synthetic import synthetic_inputs
from sil.transport import NodeInputs, open_transport

ROOT = Path(__file__).resolve().parents[2]
SCN = ROOT / "sil" / "scenarios"


def _same_outputs(a: list, b: list) -> None:
    assert len(a) == len(b)
    for pa, pb in zip(a, b):
        assert len(pa) == len(pb)
        for oa, ob in zip(pa, pb):
            assert (oa is None) == (ob is None)
            if oa is None:
                continue
            for f in oa.__dataclass_fields__:
                x, y = getattr(oa, f), getattr(ob, f)
                assert type(x) is type(y), f
                if isinstance(x, np.ndarray):
                    assert x.dtype == y.dtype and x.shape == y.shape, f
                    assert x.tobytes() == y.tobytes(), f        # NaN-safe, bit for bit
                else:
                    assert x == y or (x != x and y != y), f


def _both(tmp: Path, cfg: list[dict[str, float]], seq: list, poke=None) -> dict[str, tuple]:
    got = {}
    for kind in ("inproc", "inproc-bus"):
        log = tmp / f"{kind}.log"
        with open_transport(kind, cfg, log) as tr:
            assert tr.name == kind
            outs = []
            for k, t, ins in seq:
                if poke is not None:
                    poke(tr, k)
                outs.append(tr.exchange(k, t, ins))
            st = tr.stats()
        got[kind] = (outs, st, log.read_bytes())
    return got


@pytest.mark.parametrize("attitude", [True, False])
def test_same_frames_outputs_and_counts(tmp_path: Path, attitude: bool) -> None:
    seq = synthetic_inputs(300, np.random.default_rng(7), attitude=attitude)
    # out of range, NaN and infinite values: clamped by both, counted in the same order
    seq[3][2][0].rel_pos_m = np.array([50e3, -np.inf, 0.0])
    seq[5][2][1].mag_body_T = np.array([np.nan, 1.0, -1.0])
    seq[9][2][0].r_eci_m = [7e6, 1e5, 2e3]                       # a list works as an array does
    cfg = [{"att_source": 0.0 if attitude else 1.0}] * 2
    got = _both(tmp_path, cfg, seq)
    (oa, sa, la), (ob, sb, lb) = got["inproc"], got["inproc-bus"]
    assert la == lb and la.count(b"\n") == sa["tx"] + sa["rx"]
    _same_outputs(oa, ob)
    sa.pop("transport"), sb.pop("transport")
    assert sa == sb
    assert list(sa["clamped"]) == ["REL_POS.rel_x_m", "REL_POS.rel_y_m", "MAG.b_x_T", "MAG.b_y_T", "MAG.b_z_T"]


def test_same_log_after_years_at_10_ms_and_across_the_counter_wrap(tmp_path: Path) -> None:
    """Fractional timestamps (the C side formats them as python-can does), a clock that goes back (the
    log keeps the first line's time, as CanutilsLogWriter does) and unbounded counters."""
    base = synthetic_inputs(6, np.random.default_rng(3))
    k0 = 3650 * 86400 * 100 - 3
    seq = [(k0 + j, (k0 + j) * 0.01, ins) for j, (_, _, ins) in enumerate(base)]
    seq += [(2**24 - 3 + j, 1e6 + j * 0.001, ins) for j, (_, _, ins) in enumerate(base)]
    seq += [(2**24 + 10 + j, 1e6 + 0.5 + j * 0.007, ins) for j, (_, _, ins) in enumerate(base)]
    cfg = [{"att_source": 0.0, "dt_s": 0.01}] * 2
    got = _both(tmp_path, cfg, seq)
    assert got["inproc"][2] == got["inproc-bus"][2]
    assert b"(315359999.970000) inproc0 " in got["inproc"][2]
    _same_outputs(got["inproc"][0], got["inproc-bus"][0])


def test_odd_replies_are_sorted_out_as_on_the_bus(tmp_path: Path) -> None:
    """A stale TICK pushed into node 1 makes it answer twice in one cycle: late frames the harness must
    skip, as python-can's path does (the in-library bus hands such a cycle to _Collector)."""
    seq = synthetic_inputs(30, np.random.default_rng(5))
    tick_id = 0x01AD0100

    def poke(tr, k: int) -> None:
        if k in (4, 11, 12):
            tr._nodes[0].push([(tick_id, 8, 1, (k + 100).to_bytes(3, "little") + bytes(5))])

    got = _both(tmp_path, [{"att_source": 0.0}] * 2, seq, poke)
    (oa, sa, la), (ob, sb, lb) = got["inproc"], got["inproc-bus"]
    assert sa["late"] > 0
    _same_outputs(oa, ob)
    assert la == lb
    sa.pop("transport"), sb.pop("transport")
    assert sa == sb


def test_bad_inputs_are_refused_as_before(tmp_path: Path) -> None:
    k, t, ins = synthetic_inputs(1, np.random.default_rng(0))[0]
    with open_transport("inproc", [{}, {}], tmp_path / "x.log") as tr:
        bad = [NodeInputs(**{**ins[0].__dict__, "r_eci_m": np.zeros(2)}), ins[1]]
        with pytest.raises(ValueError, match="r_eci_m: 3 values needed, got 2"):
            tr.exchange(k, t, bad)
        bad = [NodeInputs(**{**ins[0].__dict__, "q_body_orb": np.zeros(5)}), ins[1]]
        with pytest.raises(ValueError, match="q_body_orb: 4 values needed, got 5"):
            tr.exchange(k, t, bad)
        with pytest.raises(ValueError, match="whole number of milliseconds"):
            tr.exchange(k, 0.0001, ins)
        assert tr.stats()["tx"] == 0                       # nothing was sent
        assert all(o is not None for o in tr.exchange(k, t, ins))
    with pytest.raises(Exception, match="bus must be one of"):
        open_transport("inproc", [{}, {}], tmp_path / "y.log", bus="socket")


def _gunzip(p: Path) -> bytes:
    with gzip.open(p) as f:
        return f.read()


@pytest.mark.parametrize("name,hours", [("short", 0.2), ("paper", 0.25)])
def test_closed_loop_is_byte_identical(tmp_path: Path, name: str, hours: float) -> None:
    """short.toml: attitude frames (truth); paper.toml: the onboard EKF, no attitude frames."""
    scn = S.load(SCN / f"{name}.toml").with_overrides(hours=hours)
    res = {kind: runner.run(scn, tmp_path / kind, kind, progress=False, figures=False) for kind in
           ("inproc", "inproc-bus")}
    a, b = tmp_path / "inproc", tmp_path / "inproc-bus"
    assert res["inproc"].summary["transport"] == "inproc" and res["inproc-bus"].summary["transport"] == "inproc-bus"
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    la, lb = _gunzip(a / "can.log.gz"), _gunzip(b / "can.log.gz")
    assert la == lb and la.count(b"\n") == res["inproc"].summary["frames"]["tx"] + res["inproc"].summary["frames"]["rx"]
    assert res["inproc"].summary["frames"] == res["inproc-bus"].summary["frames"]


def test_bench_splits_a_cycle(tmp_path: Path) -> None:
    """python -m sil bench's split: every part measured, the nested ones inside their parent."""
    from sil import bench
    scn = S.load(SCN / "paper.toml").with_overrides(hours=0.05)
    sp = bench.split_run(scn, tmp_path / "split", "inproc")
    assert sp.n_cycles == 180 and sp.loop_s > 0 and sp.results_s > 0
    assert 0 < sp.flight_s < sp.library_s < sp.exchange_s < sp.loop_s
    assert 0 < sp.plant_s < sp.loop_s and 0 < sp.truth_s and 0 < sp.record_row_s
    assert sp.plant_s + sp.exchange_s + sp.recording_s < sp.loop_s
    sp_bus = bench.split_run(scn, tmp_path / "split-bus", "inproc-bus")
    assert sp_bus.library_s is None and sp_bus.flight_s is None and sp_bus.exchange_s > 0
    # the run under the proxies is the run: the same bytes
    plain = runner.run(scn, tmp_path / "plain", "inproc", progress=False, figures=False)
    assert (plain.out_dir / "timeseries.csv").read_bytes() == (tmp_path / "split" / "timeseries.csv").read_bytes()
