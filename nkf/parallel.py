"""Data-parallel training over processes (``torch.distributed``), as ``torchrun`` starts them.

``torchrun --nproc_per_node=N -m benchmarks.cli train ...`` starts N ranks with ``RANK``,
``WORLD_SIZE``, ``LOCAL_RANK`` and a rendezvous in their environment; :func:`join` then opens
the process group: gloo on CPUs, nccl on GPUs (one per local rank).  Without those variables,
or with one rank, training runs in this process alone, as before.

How nkf.train shares a step between ranks: a step's ``batch_shapes`` shapes are drawn by every
rank from the same seeded generator, rank r computes the gradients of shapes r, r + N, ...,
and one all-reduce sums the gradients (each already divided by ``batch_shapes``) and the loss
parts.  So every rank takes the same optimiser step, and the run follows the same path, up to
float rounding, as one process with the whole batch; it can be resumed with any number of ranks.
"""

from __future__ import annotations

import datetime as dt
import os
from collections.abc import Callable
from dataclasses import dataclass

import torch
import torch.distributed as dist


@dataclass(frozen=True)
class Ranks:
    """This process's place among the ranks of a run: ``rank`` of ``size``; ``local`` on its machine."""

    rank: int = 0
    size: int = 1
    local: int = 0

    @property
    def main(self) -> bool:
        """Whether this rank writes the run's files (checkpoints, curves, model.pt)."""
        return self.rank == 0

    def slots(self, batch: int) -> range:
        """The shapes of a ``batch``-shape step that this rank computes."""
        return range(self.rank, batch, self.size)


def launched() -> Ranks:
    """The ranks that the environment (torchrun, or srun with the same variables) describes."""
    size = int(os.environ.get("WORLD_SIZE", "1"))
    return Ranks(int(os.environ.get("RANK", "0")), size, int(os.environ.get("LOCAL_RANK", "0")))


def join(device: torch.device) -> tuple[Ranks, torch.device]:
    """Open the process group if several ranks were launched; returns the ranks and this rank's device."""
    ranks = launched()
    if ranks.size == 1:
        return ranks, device
    if device.type == "cuda":
        device = torch.device("cuda", ranks.local)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        # long enough for rank 0 to build a missing dataset or validate while the others wait
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo", timeout=dt.timedelta(hours=2))
    return ranks, device


def barrier(ranks: Ranks) -> None:
    """Wait until every rank is here (nothing with one rank)."""
    if ranks.size > 1:
        dist.barrier()


def main_first(device: torch.device, prepare: Callable[[], None]) -> Ranks:
    """Join the ranks (:func:`join`) and run ``prepare`` on rank 0 alone, e.g. to build what the run reads,
    while the others wait for it; returns the ranks."""
    ranks, _ = join(device)
    if ranks.main:
        prepare()
    barrier(ranks)
    return ranks


def leave(ranks: Ranks) -> None:
    """Wait for every rank, then close the process group (nothing with one rank)."""
    if ranks.size > 1 and dist.is_initialized():
        dist.barrier()
        dist.destroy_process_group()


def broadcast_weights(module: torch.nn.Module, ranks: Ranks) -> None:
    """Give every rank rank 0's parameters and buffers."""
    if ranks.size > 1:
        for tensor in [*module.parameters(), *module.buffers()]:
            dist.broadcast(tensor.data, 0)


def sum_gradients(module: torch.nn.Module, parts: dict[str, float], ranks: Ranks) -> dict[str, float]:
    """Sum every parameter's gradient and the loss ``parts`` over the ranks, in one all-reduce.

    Returns the summed parts; a gradient no rank computed stays None.
    """
    if ranks.size == 1:
        return parts
    params = [p for p in module.parameters() if p.requires_grad]
    device = params[0].device
    names = sorted(parts)
    present = torch.tensor([p.grad is not None for p in params], dtype=torch.float32, device=device)
    flat = torch.cat([*(p.grad.reshape(-1).float() if p.grad is not None else torch.zeros(p.numel(), device=device)
                        for p in params),
                      torch.tensor([parts[n] for n in names], dtype=torch.float32, device=device), present])
    dist.all_reduce(flat)
    offset = 0
    for p, had in zip(params, flat[-len(params):].tolist()):
        chunk = flat[offset: offset + p.numel()].view_as(p)
        offset += p.numel()
        if had > 0:
            p.grad = chunk.to(p.dtype).clone()
    return {n: float(v) for n, v in zip(names, flat[offset: offset + len(names)].tolist())}
