"""Where independent tasks run: in this process, or on a Dask cluster (``dask.distributed``).

A :class:`Cluster` names the cluster: the address of a running scheduler (``tcp://HOST:PORT``),
or a number of worker processes for a ``LocalCluster`` on this machine; neither means in-process.

Tasks go to the workers and their results come back to the caller in completion order, so the
caller stays the only writer of shared state (the results store, a dataset's index).  Workers
write their own files (meshes, shape folders) atomically, to a filesystem that every machine
sees under the same paths, and the paths handed to them are absolute.  When a worker dies, the
scheduler reruns its tasks on another; a task that has killed ``allowed-failures`` (3) workers
comes back as a :class:`TaskFailed` instead of a result.  Workers import this project, so every
machine needs the same version of it installed.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

SCHEMES = ("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")


class ClusterError(RuntimeError):
    """No cluster can be reached or started as asked; the message says why."""


@dataclass(frozen=True)
class TaskFailed:
    """A task that raised, or whose workers kept dying: ``reason`` is one line."""

    reason: str


@dataclass(frozen=True)
class Cluster:
    """scheduler: address of a running Dask scheduler; workers: start a LocalCluster of this many
    processes with ``threads`` threads each. Neither: run in this process."""

    scheduler: str = ""
    workers: int = 0
    threads: int = 1

    def __post_init__(self) -> None:
        if self.scheduler and self.workers:
            raise ClusterError("give a scheduler address or a number of local workers, not both")
        if self.workers < 0 or self.threads < 1:
            raise ClusterError(f"workers must be >= 0 and threads >= 1 (got {self.workers}, {self.threads})")
        if self.scheduler and not self.scheduler.startswith(SCHEMES):
            raise ClusterError(f"scheduler {self.scheduler!r}: expected an address like tcp://HOST:8786")

    @property
    def in_process(self) -> bool:
        return not self.scheduler and not self.workers


@contextmanager
def connect(cluster: Cluster, log: Callable[[str], None] | None = None) -> Iterator[Any]:
    """A ``distributed.Client`` of ``cluster`` for the duration of the block (None when in-process).

    ``log`` gets one line naming the cluster (:func:`describe`) once the client is open.
    """
    if cluster.in_process:
        yield None
        return
    with _open(cluster) as client:
        if log is not None:
            log(describe(client))
        yield client


@contextmanager
def _open(cluster: Cluster) -> Iterator[Any]:
    """A client of the running scheduler ``cluster`` names, or of a LocalCluster started for the block."""
    from distributed import Client, LocalCluster

    if cluster.scheduler:
        try:
            client = Client(cluster.scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise ClusterError(f"{cluster.scheduler}: no Dask scheduler answers there ({exc})") from None
        with client:
            yield client
        return
    # single-threaded numerics in every worker (the nanny sets OMP_NUM_THREADS=1 by default)
    env = {name: str(cluster.threads) for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
    with LocalCluster(n_workers=cluster.workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      env=env) as local, Client(local) as client:
        yield client


def workers_of(client: Any) -> int:
    """How many workers ``client``'s scheduler has now."""
    return len(client.scheduler_info(n_workers=-1)["workers"])


def describe(client: Any) -> str:
    """One line naming the cluster a command runs on ('' in-process), for its log."""
    if client is None:
        return ""
    n = workers_of(client)
    return f"Dask cluster {client.scheduler.address}: {n} worker{'' if n == 1 else 's'}"


def completed(client: Any, fn: Callable[[Any], Any], items: Sequence[Any]) -> Iterator[tuple[int, Any]]:
    """(index, ``fn(items[index])`` or a :class:`TaskFailed`) of every item, as the cluster finishes them."""
    from distributed import as_completed

    futures = client.map(fn, list(items), pure=False)
    index = {future.key: i for i, future in enumerate(futures)}
    for future in as_completed(futures):
        i = index[future.key]
        if future.status == "finished":
            yield i, future.result()
        elif future.status == "cancelled":  # the scheduler went away: what is stored stays, a rerun resumes
            raise ClusterError("the cluster cancelled the remaining tasks (scheduler lost?); rerun to resume")
        else:
            exc = future.exception()
            name = type(exc).__name__
            if name == "KilledWorker":
                yield i, TaskFailed("the worker process died on it each time it ran (a native library crashed)")
            else:
                yield i, TaskFailed(f"{name}: {exc}")
        future.release()


def absolute(path: os.PathLike | str) -> str:
    """``path`` as an absolute path string, the form workers on other machines can use."""
    return os.path.abspath(os.fspath(path))


def add_arguments(parser: Any, local_workers: bool = True) -> None:
    """``--scheduler`` (and, with ``local_workers``, ``--workers N`` for a LocalCluster) on an argparse parser."""
    parser.add_argument("--scheduler", default="", metavar="tcp://HOST:PORT",
                        help="run the tasks on the Dask cluster of this scheduler (its workers must see this "
                             "filesystem under the same paths)")
    if local_workers:
        parser.add_argument("--workers", type=int, default=0, metavar="N",
                            help="run the tasks on a Dask LocalCluster of N worker processes on this machine "
                                 "(default: in this process)")


def from_args(args: Any, parser: Any, local_workers: bool = True) -> Cluster:
    """The :class:`Cluster` that ``--scheduler`` (and ``--workers``) ask for (argparse errors for bad values)."""
    try:
        return Cluster(scheduler=args.scheduler, workers=args.workers if local_workers else 0)
    except ClusterError as exc:
        parser.error(str(exc))
        raise
