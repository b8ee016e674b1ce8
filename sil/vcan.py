"""The "vcan" transport: one build/can/fsw_node process per satellite on a real SocketCAN interface.

python-can `socketcan` on vcan0 (docs/can-tools.md, docs/vm-vcan.md): the processes are started
with --lockstep, watched (a node that dies raises NodeDied with its exit status and last output)
and always reaped (SIGTERM, then SIGKILL; PR_SET_PDEATHSIG so none outlives the harness). Each
node's output goes to <log stem>.node<i>.out: the lines of fsw/app/fsw_node_protocol.h ("ready" when
it listens, at exit the counters parse_node_counters reads).
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import can

from sil import _fsw_abi as abi
from sil.transport import (BABBLE_FRAMES_PER_CYCLE, NODE_EXE, REPLY_TYPES, NodeDied, NodeInputs, NodeOutputs,
                           Transport, TransportError, _Collector)

READY = abi.FSW_NODE_LINE_READY.encode()      # the node's line once its socket is bound


def _pdeathsig() -> None:
    """In the child before exec: SIGTERM when the harness dies, so no node outlives it."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001
        pass


class VcanTransport(Transport):
    """One fsw_node process per satellite on a real SocketCAN interface."""

    name = "vcan"

    def __init__(self, node_configs: list[dict[str, float]], log_path: Path | str, *, iface: str = "vcan0",
                 node_exe: Path | str = NODE_EXE, reply_timeout_s: float = 2.0, start_timeout_s: float = 60.0,
                 stop_timeout_s: float = 10.0, log_frames: bool = True) -> None:
        if not Path("/sys/class/net", iface).exists():
            raise TransportError(
                f"no CAN interface {iface} on this machine (this kernel has no SocketCAN/vcan?): run inside "
                f"the VM with scripts/vm/run.sh, or use the 'inproc' transport")
        node_exe = Path(node_exe)
        if not os.access(node_exe, os.X_OK):
            raise TransportError(f"{node_exe} is not built: run `make can`")
        if not (reply_timeout_s > 0 and start_timeout_s > 0 and stop_timeout_s > 0):
            raise TransportError("timeouts must be positive")
        super().__init__(node_configs, log_path, iface, log_frames)
        self.iface = iface
        self.reply_timeout_s = float(reply_timeout_s)
        self.stop_timeout_s = float(stop_timeout_s)
        self.procs: list[subprocess.Popen[bytes]] = []
        self.node_logs: list[Path] = []
        self.exit_codes: list[int | None] = [None] * self.n_nodes
        self._bus = None
        self._node_exe = node_exe
        self._start_timeout_s = float(start_timeout_s)
        self._stopped: set[int] = set()       # nodes a [faults] node_dead has frozen (SIGSTOP)
        self._stuck_frame: list[tuple[int, bytes] | None] = [None] * self.n_nodes
        try:
            self._bus = can.Bus(interface="socketcan", channel=iface, receive_own_messages=False,
                                can_filters=[{"can_id": abi.FSW_CAN_ID_BLOCK, "can_mask": abi.FSW_CAN_ID_BLOCK_MASK,
                                             "extended": True}])
            for i in range(self.n_nodes):
                self.procs.append(self._spawn(i, "wb"))
                self.node_logs.append(self._node_paths(i)[1])
            self._wait_ready(start_timeout_s)
        except BaseException:
            self.close()
            raise

    def _node_paths(self, i: int) -> tuple[Path, Path]:
        stem = self.log_path.name.rsplit(".", 1)[0]
        return (self.log_path.parent / f"{stem}.node{i + 1}.cfg", self.log_path.parent / f"{stem}.node{i + 1}.out")

    def _spawn(self, i: int, mode: str) -> subprocess.Popen[bytes]:
        cfg_path, out_path = self._node_paths(i)
        cfg_path.write_text("".join(f"{k} = {float(v)!r}\n" for k, v in self.node_configs[i].items()))
        with open(out_path, mode) as out:
            return subprocess.Popen([str(self._node_exe), "--can", self.iface, "--node", str(i + 1), "--config",
                                     str(cfg_path), "--lockstep"], stdin=subprocess.DEVNULL, stdout=out,
                                    stderr=subprocess.STDOUT, preexec_fn=_pdeathsig)

    def _restart(self, i: int) -> None:
        """A node reset: the process is killed and started again (its state is lost)."""
        p = self.procs[i]
        if p.poll() is None:
            p.kill()
            p.wait()
        with open(self.node_logs[i], "ab") as out:
            out.write(b"\n[harness: node reset by [faults]]\n")
        self.procs[i] = self._spawn(i, "ab")
        deadline = time.monotonic() + self._start_timeout_s
        while READY not in self.node_logs[i].read_bytes().rsplit(b"[harness: node reset", 1)[-1]:
            if self.procs[i].poll() is not None:
                raise self._died(i, "restarting after a [faults] reset")
            if time.monotonic() > deadline:
                raise TransportError(f"node {i + 1} not ready {self._start_timeout_s:g} s after its reset")
            time.sleep(0.01)

    def _tail(self, i: int, n: int = 6) -> str:
        try:
            lines = self.node_logs[i].read_text(errors="replace").strip().splitlines()
        except OSError:
            return "(no output)"
        return " | ".join(lines[-n:]) if lines else "(no output)"

    def _died(self, i: int, when: str) -> NodeDied:
        rc = self.procs[i].returncode
        how = f"killed by signal {-rc}" if rc is not None and rc < 0 else f"exit status {rc}"
        return NodeDied(f"node {i + 1} (fsw_node pid {self.procs[i].pid}) died {when}: {how}; "
                        f"its last output: {self._tail(i)}  [full log: {self.node_logs[i]}]")

    def _wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        ready = [False] * self.n_nodes
        while not all(ready):
            for i, p in enumerate(self.procs):
                if ready[i]:
                    continue
                if p.poll() is not None:
                    raise self._died(i, "during start-up")
                try:
                    ready[i] = READY in self.node_logs[i].read_bytes()
                except OSError:
                    pass
            if all(ready):
                return
            if time.monotonic() > deadline:
                late = [i + 1 for i, r in enumerate(ready) if not r]
                raise TransportError(f"node(s) {late} not ready after {timeout_s:g} s; last output: "
                                     + "; ".join(self._tail(i - 1) for i in late))
            time.sleep(0.01)

    def _send(self, msg: can.Message) -> None:
        for attempt in range(200):
            try:
                self._bus.send(msg)
                return
            except can.CanOperationError as e:   # ENOBUFS: the interface queue is full for a moment
                if attempt == 199:
                    raise TransportError(f"{self.iface}: send failed: {e}") from None
                time.sleep(0.001)

    def exchange(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        self._check(counter, inputs)
        if self._faults is not None:
            return self._exchange_with_faults(counter, t_s, inputs)
        for i, p in enumerate(self.procs):
            if p.poll() is not None:
                raise self._died(i, f"before tick {counter}")
        log = self._log.on_message_received
        frames = self._cycle_frames(counter, t_s, inputs)
        for aid, data in frames:
            m = can.Message(timestamp=time.time(), arbitration_id=aid, is_extended_id=True, is_rx=False,
                            data=data, channel=self.iface, check=False)
            self._send(m)
            log(m)
        self._tx += len(frames)
        col = _Collector(self._frames, self.n_nodes, counter)
        deadline = time.monotonic() + self.reply_timeout_s
        recv = self._bus.recv
        while col.pending:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            m = recv(timeout=left)
            if m is None:
                continue
            # python-can flags every frame sent from this host (MSG_DONTROUTE) as not received;
            # on vcan that is all of them: for the log it is what the harness received.
            m.is_rx = True
            log(m)
            self._rx += 1
            col.add(m.arbitration_id, m.is_extended_id, m.data)
        outs = self._tally(col)
        for i, o in enumerate(outs):
            if o is None and self.procs[i].poll() is not None:
                raise self._died(i, f"while answering tick {counter}")
        return self._count_missed(outs)

    def _exchange_with_faults(self, counter: int, t_s: float, inputs: list[NodeInputs]) -> list[NodeOutputs | None]:
        """exchange() with the injector (sil/faults.py) at the harness's side of vcan0: the harness does
        not send the frames the bus would lose, sends corrupted ones as corrupted, floods a babbling
        node's stuck frame in its name, and passes the replies it receives through the reply faults."""
        inj = self._faults
        ts = float(t_s)
        for j in inj.resets_at(ts):
            self._restart(j)
        for j in range(self.n_nodes):
            if inj.dead(j, ts) and j not in self._stopped:
                self.procs[j].send_signal(signal.SIGSTOP)      # silent from now on, and not "died"
                self._stopped.add(j)
        for i, p in enumerate(self.procs):
            if p.poll() is not None:
                raise self._died(i, f"before tick {counter}")
        log = self._log.on_message_received
        babblers, starve = self._babble(ts)
        frames = self._cycle_frames(counter, t_s, inputs)
        for aid, data in inj.bus_tx(ts, frames, starve):
            m = can.Message(timestamp=time.time(), arbitration_id=aid, is_extended_id=True, is_rx=False,
                            data=data, channel=self.iface, check=False)
            self._send(m)
            log(m)
            self._tx += 1
        expect = [j for j in range(self.n_nodes) if j not in self._stopped and j not in babblers]
        got: list[list[tuple[int, bytes]]] = [[] for _ in range(self.n_nodes)]
        deadline = time.monotonic() + self.reply_timeout_s
        while any(len(got[j]) < len(REPLY_TYPES) for j in expect):
            left = deadline - time.monotonic()
            if left <= 0:
                break
            m = self._bus.recv(timeout=left)
            if m is None:
                continue
            node = (m.arbitration_id & abi.FSW_CAN_ID_NODE_MASK) - 1
            if 0 <= node < self.n_nodes:
                got[node].append((m.arbitration_id, bytes(m.data)))
        col = _Collector(self._frames, self.n_nodes, counter)
        for j in range(self.n_nodes):
            out = got[j]
            if j in babblers:
                if self._stuck_frame[j] is None:
                    self._stuck_frame[j] = out[0] if out else (self._frames.dipole_id(j + 1), bytes(8))
                inj.counts["babble_frames"] += BABBLE_FRAMES_PER_CYCLE
                out = [self._stuck_frame[j]] * BABBLE_FRAMES_PER_CYCLE
                for aid, data in out:              # on the wire, in the babbler's name
                    self._send(can.Message(arbitration_id=aid, is_extended_id=True, data=data, check=False))
            else:
                self._stuck_frame[j] = None
            for aid, data in inj.bus_rx(j, out, starve):
                log(can.Message(timestamp=time.time(), arbitration_id=aid, is_extended_id=True, is_rx=True,
                                data=data, channel=self.iface, check=False))
                self._rx += 1
                col.add(aid, True, data)
        return self._count_missed(self._tally(col))

    def close(self) -> None:
        if self._closed:
            return
        try:
            for j in self._stopped:
                if self.procs[j].poll() is None:
                    self.procs[j].send_signal(signal.SIGCONT)
            for p in self.procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGTERM)
            for i, p in enumerate(self.procs):
                try:
                    self.exit_codes[i] = p.wait(timeout=self.stop_timeout_s)
                except subprocess.TimeoutExpired:
                    p.kill()
                    self.exit_codes[i] = p.wait()
                self._node_counters[i] = parse_node_counters(self.node_logs[i])
        finally:
            if self._bus is not None:
                self._bus.shutdown()
            super().close()

    def stats(self) -> dict[str, Any]:
        s = super().stats()
        s["exit_codes"] = list(self.exit_codes)
        return s


def parse_node_counters(path: Path) -> dict[str, int] | None:
    """The counters fsw_node prints at exit (FSW_NODE_LINE_COUNTERS " node=N key=value ...")."""
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        if line.startswith(abi.FSW_NODE_LINE_COUNTERS + " "):
            out: dict[str, int] = {}
            for tok in line.split()[2:]:
                k, _, v = tok.partition("=")
                if v.isdigit():
                    out[k] = int(v)
            return out
    return None



__all__ = ["VcanTransport", "parse_node_counters"]
