#!/usr/bin/env python3
"""How much slower the VM is: run once on the host and once inside, compare (docs/vm-vcan.md).

    .venv/bin/python scripts/vm/slowdown.py
    scripts/vm/run.sh -- .venv/bin/python scripts/vm/slowdown.py
"""
import time

t = time.perf_counter()
s = 0
for i in range(2_000_000):
    s += i * i
loop_s = time.perf_counter() - t

t = time.perf_counter()
import numpy as np  # noqa: E402  (the import is part of what is timed)

a = np.random.default_rng(1).standard_normal((300, 300))
for _ in range(20):
    a @ a
numpy_s = time.perf_counter() - t

t = time.perf_counter()
import can  # noqa: E402,F401

can_s = time.perf_counter() - t
print(f"python loop {loop_s:.3f} s   numpy import + 20 matmul 300x300 {numpy_s:.3f} s   import can {can_s:.3f} s")
