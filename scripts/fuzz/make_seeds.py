#!/usr/bin/env python3
"""Writes the seed corpus of the libFuzzer targets (tests/c/fuzz/corpus/<target>/).

    .venv/bin/python scripts/fuzz/make_seeds.py      # rewrites the committed seeds

Each seed is a valid input in the format its target's header comment describes: nominal
operations the fuzzer then mutates (a nominal cycle reaches states that random bytes do not:
a seeded filter, the mode ladder, accepted sensor frames). Deterministic: the same files every
time, so the smoke run of `make test-fuzz` is reproducible.
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
from sil.can_defs import load_defs  # noqa: E402

OUT = ROOT / "tests" / "c" / "fuzz" / "corpus"
DEFS = load_defs()
MSGS = sorted(DEFS.messages.values(), key=lambda m: m.type_code)   # the codec's enum order


def f32(x: float) -> bytes:
    return struct.pack("<f", x)


def near(k: int = 0) -> bytes:
    """fuzz_real_near: selector < 192, then int16 k (value = nominal + spread k / 32768)."""
    return bytes([0]) + struct.pack("<h", k)


def write(target: str, name: str, data: bytes) -> None:
    d = OUT / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def codec() -> None:
    # every message packed from plausible values, node 1
    for i, m in enumerate(MSGS):
        ops = bytes([1, i, 1])
        for s in m.signals:
            v = 0.0 if s.is_int else 0.5 * s.maximum
            ops += f32(v) + struct.pack("<Q", min(5, s.raw_max)) + bytes([0])
        write("codec", f"pack_{m.name.lower()}", ops)
    # every message as a received, well-formed frame of node 2 (in-range values)
    vals = {m.name: [(1 if s.is_int else 0.25 * s.maximum) for s in m.signals] for m in MSGS}
    rx = b""
    for i, m in enumerate(MSGS):
        data, clamped = m.encode(vals[m.name])
        assert clamped == ()
        rx += bytes([0, 3, i, 2, 8, 1]) + data
    write("codec", "received_all", rx)
    # a foreign 11-bit frame and a remote frame
    write("codec", "foreign", bytes([0, 0]) + struct.pack("<I", 0x123) + bytes([8, 0]) + bytes(8)
          + bytes([0, 1, 0, 1, 8, 3]) + bytes(8))


def nominal_cycle_op(present: int = 0x3F) -> bytes:
    # op 3, present mask, then 22 plausible values (fuzz_node.c nominal_cycle order)
    return bytes([3, present]) + near() * 22


def node() -> None:
    head = lambda setup, counter, t_ms: bytes([setup]) + struct.pack("<IQ", counter, t_ms) + bytes([0])
    write("node", "lockstep_truth", head(0, 100, 100000) + nominal_cycle_op() * 11)
    write("node", "lockstep_ekf_node2", head(2 | 4, 7, 5000) + nominal_cycle_op(0x0F) * 11)
    write("node", "free_run", head(1, 0, 0) + (nominal_cycle_op() + bytes([4]) + struct.pack("<H", 100)) * 10)
    # ticks: duplicates, jumps, wrap of the 24-bit counter, time backwards
    ticks = b"".join(bytes([2, dc & 0xFF, dt & 0xFF]) for dc, dt in [(1, 1), (0, 0), (1, 0), (5, 5), (-3, -2), (1, 1)])
    write("node", "tick_faults", head(0, 0xFFFFFE, 1000) + nominal_cycle_op() + ticks + nominal_cycle_op())
    # raw junk frames between cycles
    junk = bytes([0]) + struct.pack("<I", 0x01AD2001) + bytes([5, 1]) + bytes(range(8))
    write("node", "junk_between", head(0, 1, 1000) + (junk + nominal_cycle_op()) * 9)


def cycle_record(fl: int, time_sel: bytes = bytes([0])) -> bytes:
    # flags, time step, then 5 vectors (15 values), a quaternion (4) and a rate (3)
    return bytes([fl]) + time_sel + near() * (15 + 4 + 3)


def cycle() -> None:
    head = lambda b0, t_ms: bytes([b0, 0]) + struct.pack("<Q", t_ms) + bytes([0])
    write("cycle", "truth_1s", head(2 << 1, 1000) + cycle_record(0x1F) * 32)
    write("cycle", "ekf_100ms", head((1 << 1) | 1, 86400000) + cycle_record(0x17) * 32)
    write("cycle", "ekf_1s_3650d", head((2 << 1) | 1, 3650 * 86400000) + cycle_record(0x17) * 32)
    jumps = [bytes([4, 5]), bytes([4, 0]), bytes([5]) + struct.pack("<H", 3000), bytes([6]) + struct.pack("<I", 10**9),
             bytes([7]) + struct.pack("<Q", 2**40 - 1) + bytes([0])]
    write("cycle", "time_jumps_10ms", head(0, 2**32 - 50) + b"".join(cycle_record(0x1F) + cycle_record(0x1F, j)
                                                                      for j in jumps))
    # config keys set first (key index, value): m_max and the gains
    write("cycle", "config_keys", bytes([(2 << 1), 3, 3]) + near(100) + bytes([40]) + near(-5) + bytes([1])
          + near(10) + struct.pack("<Q", 0) + bytes([0]) + cycle_record(0x1F) * 20)


def config() -> None:
    texts = {
        "valid_node1": (1, "# paper scenario, node 1\natt_source = 1\ndt_s = 1.0\nm_max_Am2 = 0.3\n"
                           "ekf_roll_rate_rad_s = 0.02618\nguid_dT_s = 600\n"),
        "valid_node2": (2, "node_id = 2\n  pd_law = 1   # alpha priority\n\nmode_fault_reset_s=300\n"),
        "above_hard_limit": (1, "m_max_Am2 = 0.45\n"),
        "not_whole_ms": (1, "dt_s = 0.0105\n"),
        "duplicate_key": (1, "dt_s = 1\ndt_s = 2\n"),
        "node_mismatch": (2, "node_id = 1\n"),
        "bad_lines": (1, "dt_s\n= 3\nno such key = 1\nbdot_gain = 1e400\nbdot_gain = nan\n"),
        "long_line": (1, "# " + "x" * 600 + "\n"),
        "bad_node": (3, "dt_s = 1\n"),
    }
    for name, (node_id, text) in texts.items():
        write("config", name, bytes([node_id]) + text.encode())


def main() -> int:
    codec()
    node()
    cycle()
    config()
    n = sum(1 for _ in OUT.rglob("*") if _.is_file())
    print(f"make_seeds: {n} seeds under {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
