"""Run a call into a native library in a child process, so its crash fails the call, not the run.

Cleaning (``data_gen.meshclean``) removes the inputs known to crash pymeshlab,
but a C++ library can still die on input nobody has seen yet, and a
segmentation fault ends the whole ``reproduce`` or test process with no row
and no message.  :func:`isolated` runs ``fn(*args)`` in a child process and
turns the child's death into a :class:`NativeCrash`, a one-line error that
callers record as a failed row.

The children are forked from a small server process, started once per
process with a fresh interpreter: it is single-threaded, so a child never
inherits a thread pool that was busy when it forked (torch's OpenMP threads
in the caller would be), and it never re-runs the caller's ``__main__`` the
way multiprocessing's spawn and forkserver do.  The server has numpy and
pymeshlab loaded, so a call costs one fork plus pickling its arguments and
result.  ``fn`` must be a module-level function (it is pickled by reference).
Without ``os.fork`` (Windows), or with ``NKF_NATIVE_INPROCESS=1`` (to debug a
crash in a debugger), ``fn`` is called directly.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
import subprocess
import sys
import threading
from collections.abc import Callable
from typing import Any, BinaryIO, TypeVar

T = TypeVar("T")

_HEADER = struct.Struct("<Q")
_PRELOAD = ("numpy", "pymeshlab", "data_gen.meshlab")


class NativeCrash(RuntimeError):
    """A native call ended its process (a signal or an abnormal exit) instead of returning."""


def describe_status(status: int) -> str:
    """'signal 11 (SIGSEGV)' or 'exit status N' for a ``os.waitpid`` status."""
    if os.WIFSIGNALED(status):
        number = os.WTERMSIG(status)
        try:
            return f"signal {number} ({signal.Signals(number).name})"
        except ValueError:
            return f"signal {number}"
    return f"exit status {os.WEXITSTATUS(status)}"


def _send(stream: BinaryIO, data: bytes) -> None:
    stream.write(_HEADER.pack(len(data)))
    stream.write(data)
    stream.flush()


def _receive(stream: BinaryIO) -> bytes | None:
    """One framed message, or None when the other side has gone."""
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        return None
    (size,) = _HEADER.unpack(header)
    data = stream.read(size)
    return data if len(data) == size else None


def _run_request(request: bytes) -> bytes:
    """In the forked child: compute the pickled call, pickle its outcome."""
    try:
        fn, args, kwargs = pickle.loads(request)
        outcome: tuple[str, Any] = ("ok", fn(*args, **kwargs))
    except BaseException as exc:  # every failure goes back to the caller
        outcome = ("error", exc)
    try:
        return pickle.dumps(outcome, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # an exception or result that does not pickle
        value = outcome[1]
        text = f"{type(value).__name__}: {value}" if outcome[0] == "error" else "result does not pickle"
        return pickle.dumps(("error", RuntimeError(text)))


def serve() -> None:
    """The server's loop: one forked child per request, its outcome or its death sent back."""
    for name in _PRELOAD:
        __import__(name)
    channel = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)  # what a library prints must not mix with the replies
    requests = sys.stdin.buffer
    while (request := _receive(requests)) is not None:
        read_end, write_end = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(read_end)
            with os.fdopen(write_end, "wb") as out:
                out.write(_run_request(request))
            os._exit(0)
        os.close(write_end)
        with os.fdopen(read_end, "rb") as result:
            reply = result.read()
        _, status = os.waitpid(pid, 0)
        if not (os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0 and reply):
            reply = pickle.dumps(("crash", describe_status(status)))
        _send(channel, reply)


class _Server:
    """The caller's handle on its server process (one per process; a forked caller starts its own)."""

    def __init__(self) -> None:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        self.owner = os.getpid()
        self.process = subprocess.Popen(
            [sys.executable, "-c", "from data_gen.native import serve; serve()"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)

    def alive(self) -> bool:
        return self.owner == os.getpid() and self.process.poll() is None

    def call(self, request: bytes) -> bytes | None:
        try:
            _send(self.process.stdin, request)
        except (BrokenPipeError, OSError):
            return None
        return _receive(self.process.stdout)

    def close(self) -> None:
        if self.owner == os.getpid():
            self.process.kill()
            self.process.wait()


_server: _Server | None = None
_lock = threading.Lock()


def isolated(fn: Callable[..., T], *args: Any, what: str, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)`` computed in a child process.

    Exceptions raised by ``fn`` are re-raised here.  Raises :class:`NativeCrash`
    naming ``what`` when the child dies (e.g. a segmentation fault).
    """
    global _server
    if not hasattr(os, "fork") or os.environ.get("NKF_NATIVE_INPROCESS") == "1":
        return fn(*args, **kwargs)
    request = pickle.dumps((fn, args, kwargs), protocol=pickle.HIGHEST_PROTOCOL)
    with _lock:
        if _server is None or not _server.alive():
            _server = _Server()
        reply = _server.call(request)
        if reply is None:  # the server itself is gone: start a new one next time
            _server.close()
            _server = None
            raise NativeCrash(f"{what}: the isolation server stopped unexpectedly")
    status, payload = pickle.loads(reply)
    if status == "crash":
        raise NativeCrash(f"{what}: the native library crashed ({payload})")
    if status == "error":
        raise payload
    return payload
