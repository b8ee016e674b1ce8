"""The ctypes glue to the shared objects built from the flight code (mk/can.mk).

    lib = FswLib(INPROC_LIB)                 # or libfsw_codec*.so (codec only)
    node = InprocNode(lib, 1, {"att_source": 1.0})
    replies = node.exchange(packed_frames, n)

Every constant, struct and signature comes from sil/_fsw_abi.py, generated from the C headers
(fsw/abi/gen.py; `make test` checks it is up to date); this module only loads the library, checks
that it is the build the declarations describe, and wraps a node's handle.
"""
from __future__ import annotations

import ctypes
from pathlib import Path

from sil import _fsw_abi as abi
from sil.can_defs import mission_time_ms
from sil.transport import TransportError

CanFrame = abi.fsw_can_frame_t
FRAME_SIZE = abi.FSW_CAN_FRAME_SIZE
FRAME_STRUCT = abi.FSW_CAN_FRAME_STRUCT        # the same layout, for pack_into / iter_unpack
assert FRAME_STRUCT.size == FRAME_SIZE == ctypes.sizeof(CanFrame)


class FswLib:
    """ctypes binding of a shared object built from the flight code (mk/can.mk):
    libfsw_codec*.so (codec only) or libfsw_inproc*.so (codec + node + in-process port and bus)."""

    def __init__(self, path: Path | str) -> None:
        path = Path(path)
        if not path.exists():
            raise TransportError(f"{path} is not built: run `make can`")
        self.path = path
        self.lib = ctypes.CDLL(str(path))
        L = self.lib
        L.fsw_codec_real_bytes.restype = ctypes.c_uint8
        nbytes = int(L.fsw_codec_real_bytes())
        if nbytes not in (4, 8):
            raise TransportError(f"{path}: fsw_real_t of {nbytes} bytes")
        self.real = ctypes.c_double if nbytes == 8 else ctypes.c_float
        self.Value = abi.fsw_codec_value_t(self.real)
        self.bound = abi.bind(L, self.real)
        self.has_node = hasattr(L, "fsw_inproc_create")
        self.counter_names: tuple[str, ...] = ()
        if self.has_node:
            n = int(L.fsw_inproc_n_counters())
            self.counter_names = tuple(L.fsw_inproc_counter_name(i).decode() for i in range(n))
            size = int(L.fsw_inproc_bus_abi_size())
            if size != ctypes.sizeof(abi.fsw_inproc_cycle_t):
                raise TransportError(f"{path}: fsw_inproc_cycle_t is {size} bytes, sil/_fsw_abi.py declares "
                                     f"{ctypes.sizeof(abi.fsw_inproc_cycle_t)}: rebuild (`make can`) or regenerate "
                                     f"(`make abi-gen`)")


class InprocNode:
    """One flight node inside this process (the ctypes handle of fsw_inproc_create)."""

    RX_MAX = abi.FSW_INPROC_BUS_NODE_TX_MAX      # reply frames taken per call, as the in-library bus does

    def __init__(self, lib: FswLib, node_id: int, config: dict[str, float], free_run: bool = False) -> None:
        if not lib.has_node:
            raise TransportError(f"{lib.path} has no node (fsw_inproc_*): use libfsw_inproc.so")
        self.lib = lib
        self.node_id = node_id
        keys = list(config)
        for k, v in config.items():
            if not isinstance(k, str) or isinstance(v, bool) or not isinstance(v, (int, float)):
                raise TransportError(f"node {node_id} config: {k!r} = {v!r}: keys are names, values numbers")
        ckeys = (ctypes.c_char_p * max(1, len(keys)))(*[k.encode() for k in keys])
        cvals = (ctypes.c_double * max(1, len(keys)))(*[float(config[k]) for k in keys])
        err = ctypes.create_string_buffer(512)
        h = lib.lib.fsw_inproc_create(node_id, 1 if free_run else 0, len(keys), ckeys, cvals, err, len(err))
        if not h:
            raise TransportError(f"node {node_id}: {err.value.decode()}")
        self.h = ctypes.c_void_p(h)
        self._out = ctypes.create_string_buffer(FRAME_SIZE * self.RX_MAX)
        self._counts = (ctypes.c_uint32 * len(lib.counter_names))()

    def exchange(self, frames: bytes, n: int) -> list[tuple[int, bytes]]:
        """Pushes n packed frames, runs them, returns the (id, data) frames the node sent."""
        k = self.lib.lib.fsw_inproc_exchange(self.h, frames, n, self._out, self.RX_MAX)
        return [(i, d) for i, _dlc, _fl, d in FRAME_STRUCT.iter_unpack(self._out.raw[:k * FRAME_SIZE])]

    def push(self, frames: list[tuple[int, int, int, bytes]]) -> int:
        """(id, dlc, flags, data) frames, for tests that need odd shapes."""
        buf = bytearray(FRAME_SIZE * len(frames))
        for j, (i, dlc, fl, d) in enumerate(frames):
            FRAME_STRUCT.pack_into(buf, j * FRAME_SIZE, i, dlc, fl, bytes(d).ljust(8, b"\0")[:8])
        return int(self.lib.lib.fsw_inproc_push(self.h, bytes(buf), len(frames)))

    def run(self) -> int:
        return int(self.lib.lib.fsw_inproc_run(self.h))

    def run_cycle(self, t_s: float) -> int:
        """Free-running node: one cycle at mission time t_s seconds (whole ms)."""
        return int(self.lib.lib.fsw_inproc_run_cycle(self.h, mission_time_ms(t_s)))

    def pop(self) -> list[tuple[int, bytes]]:
        k = self.lib.lib.fsw_inproc_pop(self.h, self._out, self.RX_MAX)
        return [(i, d) for i, _dlc, _fl, d in FRAME_STRUCT.iter_unpack(self._out.raw[:k * FRAME_SIZE])]

    def counters(self) -> dict[str, int]:
        n = self.lib.lib.fsw_inproc_counters(self.h, self._counts, len(self._counts))
        return {self.lib.counter_names[i]: int(self._counts[i]) for i in range(n)}

    def close(self) -> None:
        if self.h:
            self.lib.lib.fsw_inproc_destroy(self.h)
            self.h = ctypes.c_void_p(None)


__all__ = ["FswLib", "InprocNode", "CanFrame", "FRAME_SIZE", "FRAME_STRUCT"]
