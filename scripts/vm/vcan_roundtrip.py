#!/usr/bin/env python3
"""SocketCAN check and frame round-trip benchmark on a real vcan interface.

Run with the repo's .venv python where vcan0 exists (inside the VM of
scripts/vm/run.sh, or on a kernel that has vcan):

    .venv/bin/python scripts/vm/vcan_roundtrip.py [--iface vcan0] [--frames 200] [--json FILE]

Checks, each a hard failure (exit 1, message naming what failed):
  1. python-can (socketcan) -> candump: a frame sent by python-can is seen by can-utils.
  2. cansend -> python-can: a frame from can-utils arrives in python-can intact.
  3. round trip: a second process (forked, with its own python-can bus on the
     same interface) echoes every request frame under another id; every one
     of --frames requests must come back, with its own counter, in order.
The round-trip time (send of the request to receipt of the echo, two python
processes, two sockets, through the kernel's vcan driver) is reported as
median/p90/min/max; it is a measurement, not a pass criterion.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

T_START = time.perf_counter()
import can  # noqa: E402  (timed: the import alone is seconds under emulation)

T_IMPORT = time.perf_counter() - T_START

REQ_ID = 0x1A5C0100
ECHO_ID = 0x1A5C0101
STOP_ID = 0x1A5C01FF
DUMP_ID = 0x12345678
SEND_ID = 0x1ABCDE01
EFF_MASK = 0x1FFFFFFF


class CheckFailed(Exception):
    """One of the checks did not hold; the message says which and how."""


def open_bus(iface: str, ids: list[int]) -> can.BusABC:
    filters = [{"can_id": i, "can_mask": EFF_MASK, "extended": True} for i in ids] or None
    return can.Bus(interface="socketcan", channel=iface, can_filters=filters, receive_own_messages=False)


def check_to_candump(iface: str) -> str:
    """python-can sends until candump (started first, no readiness signal) has logged one frame."""
    if shutil.which("candump") is None:
        raise CheckFailed("candump not found (apt-get install can-utils)")
    dump = subprocess.Popen(
        ["candump", "-L", "-n", "1", "-T", "10000", f"{iface},{DUMP_ID:08X}:{EFF_MASK:08X}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    msg = can.Message(arbitration_id=DUMP_ID, is_extended_id=True, data=bytes.fromhex("DEADBEEF0102"))
    with open_bus(iface, []) as bus:
        deadline = time.monotonic() + 10.0
        while dump.poll() is None and time.monotonic() < deadline:
            bus.send(msg)
            time.sleep(0.1)
    out, err = dump.communicate(timeout=15)
    want = f"{iface} {DUMP_ID:08X}#DEADBEEF0102"
    if dump.returncode != 0 or want not in out:
        raise CheckFailed(f"candump did not log the python-can frame: want '{want}', got {out!r} {err!r} (rc {dump.returncode})")
    return out.strip()


def check_from_cansend(iface: str) -> str:
    if shutil.which("cansend") is None:
        raise CheckFailed("cansend not found (apt-get install can-utils)")
    with open_bus(iface, [SEND_ID]) as bus:
        subprocess.run(["cansend", iface, f"{SEND_ID:08X}#0102030405060708"], check=True, timeout=30)
        msg = bus.recv(timeout=10.0)
    if msg is None:
        raise CheckFailed("python-can received nothing within 10 s of cansend")
    if msg.arbitration_id != SEND_ID or not msg.is_extended_id or bytes(msg.data) != bytes(range(1, 9)):
        raise CheckFailed(f"cansend frame arrived altered: {msg}")
    return f"{msg.arbitration_id:08X}#{bytes(msg.data).hex().upper()}"


def echo(iface: str, ready: Any) -> None:
    """Child process: answer every request with the same payload under ECHO_ID."""
    with open_bus(iface, [REQ_ID, STOP_ID]) as bus:
        ready.set()
        while True:
            msg = bus.recv(timeout=30.0)
            if msg is None or msg.arbitration_id == STOP_ID:
                return
            bus.send(can.Message(arbitration_id=ECHO_ID, is_extended_id=True, data=msg.data))


def round_trip(iface: str, frames: int, warmup: int) -> list[float]:
    ctx = mp.get_context("fork")  # fork: the child inherits the imported python-can (seconds under TCG)
    ready = ctx.Event()
    child = ctx.Process(target=echo, args=(iface, ready), daemon=True)
    child.start()
    try:
        if not ready.wait(30.0):
            raise CheckFailed("echo process did not open its bus within 30 s")
        rtt_s: list[float] = []
        with open_bus(iface, [ECHO_ID]) as bus:
            for k in range(warmup + frames):
                payload = k.to_bytes(4, "little") + b"\xa5\x5a\x00\xff"
                t0 = time.perf_counter()
                bus.send(can.Message(arbitration_id=REQ_ID, is_extended_id=True, data=payload))
                msg = bus.recv(timeout=5.0)
                t1 = time.perf_counter()
                if msg is None:
                    raise CheckFailed(f"round trip: no echo of frame {k} within 5 s")
                if bytes(msg.data) != payload:
                    raise CheckFailed(f"round trip: frame {k} came back as {bytes(msg.data).hex()} (want {payload.hex()})")
                if k >= warmup:
                    rtt_s.append(t1 - t0)
            bus.send(can.Message(arbitration_id=STOP_ID, is_extended_id=True, data=b""))
        child.join(10.0)
        return rtt_s
    finally:
        if child.is_alive():
            child.terminate()
            child.join(5.0)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iface", default="vcan0")
    ap.add_argument("--frames", type=int, default=200, help="timed round trips (default 200)")
    ap.add_argument("--warmup", type=int, default=10, help="untimed round trips first (default 10)")
    ap.add_argument("--json", type=Path, help="write the results here")
    args = ap.parse_args(argv)
    if args.frames < 1 or args.warmup < 0:
        ap.error("--frames must be >= 1 and --warmup >= 0")

    try:
        dumped = check_to_candump(args.iface)
        print(f"ok  python-can -> candump: {dumped}")
        received = check_from_cansend(args.iface)
        print(f"ok  cansend -> python-can: {received}")
        rtt_s = round_trip(args.iface, args.frames, args.warmup)
    except (CheckFailed, can.CanError, OSError, subprocess.SubprocessError) as exc:
        print(f"FAIL {exc}", file=sys.stderr)
        return 1
    us = sorted(r * 1e6 for r in rtt_s)
    result = {
        "iface": args.iface,
        "kernel": platform.release(),
        "python_can": can.__version__,
        "import_can_s": round(T_IMPORT, 3),
        "frames": len(us),
        "warmup": args.warmup,
        "rtt_median_us": round(statistics.median(us), 1),
        "rtt_p90_us": round(us[min(len(us) - 1, int(0.9 * len(us)))], 1),
        "rtt_min_us": round(us[0], 1),
        "rtt_max_us": round(us[-1], 1),
    }
    print(
        f"ok  round trip python-can <-> python-can over {args.iface}, {len(us)} frames: "
        f"median {result['rtt_median_us']:.0f} us, p90 {result['rtt_p90_us']:.0f} us, "
        f"min {result['rtt_min_us']:.0f} us, max {result['rtt_max_us']:.0f} us "
        f"(kernel {result['kernel']}, import can {T_IMPORT:.1f} s)"
    )
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
