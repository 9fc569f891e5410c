"""`Sandbox`: uploaded files are parsed in worker processes first, where a crash cannot hurt the server.

Pinocchio's URDF parser is native code that segfaults on some inputs (a chain of 5,000 links), and
trimesh or a hostile mesh can take gigabytes; so before the server process reads an upload with either,
a worker process parses it under a memory limit (RLIMIT_AS, `memory_mb`) and a wall-time limit
(`timeout_s`, enforced by the parent, which kills the worker). The worker answers plain data — what the
store writes into the manifest — never a model. A worker that crashed (a signal), ran out of memory or
overran its time is killed and replaced; the upload gets a UrdfError / MeshError (422) saying the file
could not be parsed safely and why. Once a hand has been accepted here, the server loads it in-process.

Workers come from a `multiprocessing` forkserver whose server imported the parsers once (pinocchio,
trimesh), so a worker starts in ~20 ms and never inherits the threaded server's state; `workers` of
them run at once, more uploads wait (within their request's budget, `app.core.budget.remaining()`).
Idle workers are kept warm and reused.
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import threading
import time
import weakref
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from app.core import budget
from app.core.errors import (
    HandbenchError,
    InvalidInputError,
    MeshError,
    PayloadTooLargeError,
    UrdfError,
    WorkCancelledError,
)

_ERRORS: dict[str, type[HandbenchError]] = {
    cls.__name__: cls for cls in (UrdfError, MeshError, InvalidInputError, PayloadTooLargeError)
}
_PRELOAD = ["app.storage.sandbox", "app.storage.handfiles"]  # imported once by the forkserver
MB = 1024 * 1024
IDLE_EXIT_S = 600.0  # s an idle worker waits for work before it exits (started again on the next upload)
_COUNTS = ("busy", "parses", "crashes", "timeouts", "over_memory", "cancelled", "restarts")  # SandboxState's


@dataclass(frozen=True)
class SandboxLimits:
    """What one worker may use (defaults match `app.settings.Settings`)."""

    workers: int = 2
    """Worker processes parsing at once; further uploads wait for one."""
    memory_mb: int = 1536
    """MB of address space of a worker (RLIMIT_AS). A worker that has imported pinocchio and trimesh
    reserves ~0.5 GB; loading the Allegro hand takes its peak to ~0.55 GB."""
    timeout_s: float = 20.0
    """s one parse may take before the worker is killed."""


@dataclass(frozen=True)
class SandboxState:
    """What the sandbox has done since start, for the health check (`Sandbox.state()`)."""

    workers: int
    """Worker processes allowed (`SandboxLimits.workers`)."""
    alive: int
    """Worker processes running now (idle or parsing)."""
    busy: int
    """Parses in progress."""
    parses: int
    """Parses finished with an answer (accepted or refused with a message)."""
    crashes: int
    """Workers that died of a signal or exited while parsing."""
    timeouts: int
    """Workers killed for taking longer than `timeout_s`."""
    over_memory: int
    """Parses stopped by the memory limit."""
    cancelled: int
    """Workers killed because the request's budget ran out while they parsed."""
    restarts: int
    """Workers started to replace a killed or crashed one."""


class _Worker:
    """One worker process and the parent's end of its pipe."""

    def __init__(self, ctx, memory_mb: int, test_hooks: bool):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(
            target=serve, args=(child, memory_mb * MB, test_hooks), daemon=True, name="handbench-sandbox"
        )
        self.process.start()
        child.close()
        self.last_used = time.monotonic()

    def alive(self) -> bool:
        return self.process.is_alive()

    def fresh(self) -> bool:
        """Alive and used recently enough that it cannot be exiting of idleness (half of IDLE_EXIT_S)."""
        return time.monotonic() - self.last_used < IDLE_EXIT_S / 2 and self.alive()

    def kill(self) -> None:
        try:
            self.process.kill()
            self.process.join(2.0)
        except (OSError, ValueError, AssertionError):
            pass
        self.conn.close()


class Sandbox:
    """A small pool of parsing processes; thread-safe. `check_hand` / `check_mesh` are the only entries."""

    def __init__(
        self,
        limits: SandboxLimits = SandboxLimits(),  # noqa: B008 (frozen)
        *,
        test_hooks: bool = False,
        test_delay_s: float = 0.0,
    ):
        """`test_hooks` enables the test operations of `call` in the workers; `test_delay_s` (with them) makes
        every parse sleep first, as a slow file would."""
        self.limits = limits
        self.test_hooks = test_hooks
        self.test_delay_s = test_delay_s if test_hooks else 0.0
        self._ctx = _context()
        self._slots: queue.LifoQueue[_Worker | None] = queue.LifoQueue()
        for _ in range(limits.workers):
            self._slots.put(None)  # a slot without a worker yet: started on first use
        self._lock = threading.Lock()
        self._workers: set[_Worker] = set()
        self._counts = dict.fromkeys(_COUNTS, 0)
        self._closed = False
        weakref.finalize(self, _kill_all, self._workers)  # a sandbox dropped without close(): no idle workers left

    # ---- the two checks ---------------------------------------------------------------------------
    def check_hand(self, urdf: Path, files: Path) -> dict:
        """Parse a staged hand (its URDF, hand.toml, meshes) in a worker; the manifest's facts about it
        (see `app.storage.handfiles.hand_facts`), or the error the parse raised."""
        return self._run("hand", (str(urdf), str(files)), UrdfError, "the URDF")

    def check_mesh(self, path: Path, filename: str, scale: float, max_faces: int) -> dict:
        """Read a staged object mesh in a worker; its faces, vertices, watertight flag and extents (m)."""
        return self._run("mesh", (str(path), filename, float(scale), int(max_faces)), MeshError, "the mesh")

    def call(self, op: str, *args: Any, delay_s: float = 0.0) -> Any:
        """Run a test hook (`op` "echo", "crash", "sleep"; only with `test_hooks`), or a check after a delay."""
        if not self.test_hooks:
            raise InvalidInputError("sandbox test hooks are off", field="op")
        return self._run(op, args, UrdfError, "the file", delay_s=delay_s)

    # ---- state and lifetime -----------------------------------------------------------------------
    def state(self) -> SandboxState:
        """A snapshot for the health check."""
        with self._lock:
            alive = sum(1 for w in self._workers if w.alive())
            return SandboxState(self.limits.workers, alive, **self._counts)

    def warm(self) -> None:
        """Start one worker now (in the background), so the first upload does not wait for the parsers' import."""

        def start() -> None:
            try:
                slot = self._slots.get_nowait()
            except queue.Empty:
                return
            try:
                self._slots.put(slot if slot is not None and slot.fresh() else self._start())
            except Exception:  # noqa: BLE001 (a failed warm-up is retried on first use)
                self._slots.put(None)

        threading.Thread(target=start, name="handbench-sandbox-warm", daemon=True).start()

    def close(self) -> None:
        """Stop every worker (idle ones at once; busy ones are killed too)."""
        with self._lock:
            self._closed = True
            workers = list(self._workers)
            self._workers.clear()
        for w in workers:
            w.kill()

    # ---- machinery --------------------------------------------------------------------------------
    def _start(self) -> _Worker:
        worker = _Worker(self._ctx, self.limits.memory_mb, self.test_hooks)
        with self._lock:
            self._workers.add(worker)
        return worker

    def _acquire(self) -> _Worker:
        wait = budget.remaining(default=self.limits.timeout_s * 4)
        try:
            slot = self._slots.get(timeout=max(wait, 0.001))
        except queue.Empty:
            raise WorkCancelledError("the upload waited for a free parsing process past its time budget") from None
        if slot is not None and slot.fresh():
            return slot
        try:
            if slot is not None:
                self._discard(slot)
            return self._start()
        except BaseException:
            self._slots.put(None)
            raise

    def _discard(self, worker: _Worker) -> None:
        worker.kill()
        with self._lock:
            self._workers.discard(worker)

    def _run(self, op: str, args: tuple, error: type[HandbenchError], what: str, *, delay_s: float = 0.0) -> Any:
        delay_s = delay_s or self.test_delay_s
        worker = self._acquire()
        if budget.remaining(default=1.0) <= 0.0:  # the budget ran out while waiting for a worker: do not start
            self._slots.put(worker)
            self._count("cancelled")
            raise WorkCancelledError("the upload's time budget ran out before a parsing process was free")
        with self._lock:
            self._counts["busy"] += 1
        try:
            reply = self._exchange(worker, (op, args, delay_s), error, what)
        except BaseException:
            self._slots.put(self._replacement(worker))  # crashed, killed, or over its memory: never reused
            raise
        finally:
            with self._lock:
                self._counts["busy"] -= 1
        worker.last_used = time.monotonic()
        self._slots.put(worker)
        if reply[0] == "ok":
            return reply[1]
        cls = _ERRORS.get(reply[1], error)
        raise cls(reply[2], field=reply[3])

    def _exchange(self, worker: _Worker, message: tuple, error: type[HandbenchError], what: str) -> tuple:
        """Send one request and wait for its reply; raises for a crash, a limit, or the budget running out."""
        own = self.limits.timeout_s
        allowed = budget.remaining(default=own)
        wait = min(own, allowed)
        started = time.monotonic()
        try:
            worker.conn.send(message)
            ready = worker.conn.poll(wait)
            reply = worker.conn.recv() if ready else None
        except (EOFError, OSError, BrokenPipeError):
            reply = None
            ready = True
        if reply is None and not ready:
            self._count("timeouts" if allowed >= own else "cancelled")
            if allowed >= own:
                raise error(
                    f"{what} could not be parsed safely: it took longer than {own:g} s (HANDBENCH_SANDBOX_TIMEOUT)"
                )
            raise WorkCancelledError(
                f"the upload's parse was stopped after {time.monotonic() - started:.1f} s: its time budget ran out"
            )
        if reply is None:
            self._count("crashes")
            raise error(f"{what} could not be parsed safely: the parser crashed ({_death(worker)})")
        if reply[0] == "memory":
            self._count("over_memory")
            raise error(
                f"{what} could not be parsed safely: it needed more than the memory limit of "
                f"{self.limits.memory_mb} MB (HANDBENCH_SANDBOX_MEMORY_MB)"
            )
        self._count("parses")
        return reply

    def _count(self, key: str) -> None:
        with self._lock:
            self._counts[key] += 1

    def _replacement(self, worker: _Worker) -> _Worker | None:
        self._discard(worker)
        with self._lock:
            if self._closed:
                return None
            self._counts["restarts"] += 1
        try:
            return self._start()
        except Exception:  # noqa: BLE001 (started again on next use)
            return None


def _kill_all(workers: set[_Worker]) -> None:
    for worker in list(workers):
        worker.kill()
    workers.clear()


def _context():
    """A forkserver context whose server has imported the parsers (spawn where there is no forkserver)."""
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(_PRELOAD)
    return ctx


def _death(worker: _Worker) -> str:
    """'signal SIGSEGV' / 'exit code 3' / 'cause unknown' for a worker that stopped answering."""
    worker.process.join(2.0)
    code = worker.process.exitcode
    if code is None:
        return "cause unknown"
    if code < 0:
        try:
            return f"signal {signal.Signals(-code).name}"
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


# ---- the worker side ---------------------------------------------------------------------------------


def serve(conn: Connection, memory_bytes: int, test_hooks: bool) -> None:
    """A worker's loop: limit its memory, then answer requests until the pipe closes or it idles IDLE_EXIT_S."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the server's to handle
    _limit_memory(memory_bytes)
    ops = dict(_OPS) | (_TEST_OPS if test_hooks else {})
    while True:
        try:
            if not conn.poll(IDLE_EXIT_S):
                return
            op, args, delay_s = conn.recv()
        except (EOFError, OSError):
            return
        conn.send(_answer(ops, op, args, delay_s if test_hooks else 0.0))


def _answer(ops: dict, op: str, args: tuple, delay_s: float) -> tuple:
    try:
        if delay_s:
            time.sleep(delay_s)
        if op not in ops:
            raise InvalidInputError(f"unknown sandbox operation {op!r}; valid: {', '.join(ops)}")
        return ("ok", ops[op](*args))
    except HandbenchError as exc:
        return ("error", type(exc).__name__, exc.message, exc.field)
    except MemoryError:
        return ("memory",)
    except RecursionError:
        return ("error", "", "the file is nested too deeply to parse", "file")
    except Exception as exc:  # noqa: BLE001 (a parser's own failure on hostile input: refused, not a 500)
        return ("error", "", f"the parser failed: {type(exc).__name__}: {str(exc)[:300]}", "file")


def _limit_memory(memory_bytes: int) -> None:
    try:
        import resource
    except ImportError:  # not POSIX: no limit (the process is still apart from the server)
        return
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = memory_bytes if hard == resource.RLIM_INFINITY else min(memory_bytes, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))


def _check_hand(urdf: str, files: str) -> dict:
    from app.storage.handfiles import hand_facts

    return hand_facts(Path(urdf), Path(files))


def _check_mesh(path: str, filename: str, scale: float, max_faces: int) -> dict:
    from app.core.objects import load_mesh

    mesh = load_mesh(Path(path), filename, scale=scale, max_faces=max_faces)
    return {
        "faces": int(len(mesh.faces)),
        "vertices": int(len(mesh.vertices)),
        "watertight": bool(mesh.is_watertight),
        "extents": [float(e) for e in mesh.extents],
    }


def _crash() -> None:
    os.kill(os.getpid(), signal.SIGSEGV)


def _allocate(megabytes: int) -> int:
    return len(bytearray(megabytes * MB))


_OPS = {"hand": _check_hand, "mesh": _check_mesh}
_TEST_OPS = {"echo": lambda *a: a, "crash": _crash, "sleep": time.sleep, "allocate": _allocate, "pid": os.getpid}
