"""Several processes of one host on one run: pewarp's torch.distributed plumbing (``torchrun``).

``torchrun --nproc_per_node=K train/run.py ...`` starts K processes and gives each ``WORLD_SIZE``, ``RANK``,
``LOCAL_RANK``, ``LOCAL_WORLD_SIZE``, ``MASTER_ADDR`` and ``MASTER_PORT``. Each process (rank) then owns an engine
of its own on its own device (``cuda:LOCAL_RANK``; every rank on ``cpu`` with ``--device cpu``) with games of its
own (``rank_seed``), and the two learners average their gradients through RSL-RL PPO's multi-GPU path
(``multi_gpu_cfg``). RSL-RL's PPO takes the ranks and the world size from that dict but leaves the process group
to its ``OnPolicyRunner``, which pewarp does not use and which hard-codes NCCL: ``init`` starts the group itself,
NCCL on CUDA and gloo on the CPU.

Without ``WORLD_SIZE`` (or with 1) nothing here starts a group and every helper is the identity: a plain run is
the one-process program, bit for bit. The helpers read the state of ``torch.distributed`` (not the environment),
so code that runs in a process group someone else started (a test's spawned workers) sees the same ranks.
"""

from __future__ import annotations

import datetime
import os
from dataclasses import dataclass

import torch
import torch.distributed as dist

from pewarp.config import ConfigError

RANK_SEED_STRIDE = 1_000_003
"""Rank r's engine draws its games from seed ``seed + RANK_SEED_STRIDE * r`` (``rank_seed``): game g of rank r
starts from Warp's ``rand_init(seed_r, g)``, a stream of its own, so no rank replays another's games. A resume moves
the seed of every rank by ``7919 * iterations done``; the stride is a prime other than 7919, so the seeds of two ranks
meet after resumes only for ranks 7919 or more apart."""


class DistributedError(ConfigError):
    """A launch that cannot run distributed (one line, printed by rank 0 as ``error: ...``)."""


@dataclass(frozen=True)
class Launch:
    """What torchrun put in this process's environment (all 0/1 without torchrun)."""

    rank: int = 0
    local_rank: int = 0
    world_size: int = 1
    local_world_size: int = 1

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def main(self) -> bool:
        return self.rank == 0


def _env_int(environ, name: str, default: int) -> int:
    text = environ.get(name)
    if text is None or text == "":
        return default
    try:
        return int(text)
    except ValueError:
        raise DistributedError(f"environment variable {name}={text!r}: expected an integer (set by torchrun)") from None


def from_env(environ=None) -> Launch:
    """The launch described by the environment (torchrun's variables), checked; nothing is started."""
    environ = os.environ if environ is None else environ
    world = _env_int(environ, "WORLD_SIZE", 1)
    if world <= 1:
        return Launch()
    rank = _env_int(environ, "RANK", 0)
    local = _env_int(environ, "LOCAL_RANK", rank)
    local_world = _env_int(environ, "LOCAL_WORLD_SIZE", world)
    if not 0 <= rank < world or not 0 <= local < local_world:
        raise DistributedError(f"RANK={rank}, LOCAL_RANK={local} do not fit WORLD_SIZE={world}, "
                               f"LOCAL_WORLD_SIZE={local_world} (start the processes with torchrun)")
    return Launch(rank, local, world, local_world)


def quiet_unless_main(launch: Launch) -> None:
    """Ranks other than 0 print nothing: Warp's start-up banner and module-load lines (its info messages) off."""
    if launch.main:
        return
    import warp as wp

    wp.config.log_level = max(int(getattr(wp.config, "log_level", 0)), int(getattr(wp, "LOG_WARNING", 30)))
    wp.config.quiet = True  # (older Warp)


def cuda_devices() -> int:
    """CUDA devices visible to both Warp (the engine) and torch (the learners)."""
    import warp as wp

    from pewarp.engine import init_warp

    init_warp()
    n = wp.get_cuda_device_count() if wp.is_cuda_available() else 0
    return min(n, torch.cuda.device_count() if torch.cuda.is_available() else 0)


def rank_device(launch: Launch, device: str | None) -> str:
    """The device of this process: without torchrun ``resolve_device(device)`` as always; under torchrun
    ``cuda:LOCAL_RANK`` where CUDA is asked for (``cuda``, ``cuda:N``) or, without ``--device``, present, and ``cpu``
    with ``--device cpu``. One GPU per process: more processes on this host than visible GPUs is a
    ``DistributedError``."""
    from pewarp.engine import resolve_device

    if not launch.distributed:
        return resolve_device(device)
    n = cuda_devices()
    cuda = device.startswith("cuda") if device else n > 0
    if not cuda:
        return resolve_device(device)
    if launch.local_world_size > n:
        asked = f"--device {device}" if device else "CUDA (no --device)"
        raise DistributedError(f"torchrun started {launch.local_world_size} processes on this host with {asked}, "
                               f"but {n} CUDA device{'' if n == 1 else 's'} {'is' if n == 1 else 'are'} visible: one GPU "
                               f"per process (use --nproc_per_node {n} or fewer, or --device cpu)" if n else
                               f"torchrun started {launch.local_world_size} processes on this host with {asked}, but no "
                               f"CUDA device is visible (use --device cpu: every process then runs on the CPU)")
    return resolve_device(f"cuda:{launch.local_rank}")


def init(launch: Launch, device: str, timeout_s: float | None = None) -> bool:
    """Start the process group of ``launch`` (NCCL for a CUDA ``device``, else gloo); False (nothing started) without
    torchrun or where a group already exists. Call it on every rank before any collective."""
    if not launch.distributed or (dist.is_available() and dist.is_initialized()):
        return False
    if not dist.is_available():
        raise DistributedError("this torch build has no torch.distributed: run in one process (without torchrun)")
    for name in ("MASTER_ADDR", "MASTER_PORT"):
        if not os.environ.get(name):
            raise DistributedError(f"WORLD_SIZE={launch.world_size} is set but {name} is not: start the processes with "
                                   f"torchrun --nproc_per_node={launch.world_size} (or unset WORLD_SIZE for one process)")
    cuda = device.startswith("cuda")
    if cuda:
        torch.cuda.set_device(torch.device(device))
    kw = {} if timeout_s is None else {"timeout": datetime.timedelta(seconds=timeout_s)}
    try:
        dist.init_process_group("nccl" if cuda else "gloo", rank=launch.rank, world_size=launch.world_size, **kw)
    except (RuntimeError, ValueError) as e:
        raise DistributedError(f"cannot start the process group of {launch.world_size} processes: "
                               f"{' '.join(str(e).split())[:300]}") from e
    return True


def shutdown() -> None:
    """Leave the process group (where one was started)."""
    if dist.is_available() and dist.is_initialized():
        dist.destroy_process_group()


# ------------------------------------------------------------------------------------ helpers (identity alone)
def active() -> bool:
    return dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1


def world_size() -> int:
    return dist.get_world_size() if active() else 1


def rank() -> int:
    return dist.get_rank() if active() else 0


def is_main() -> bool:
    return rank() == 0


def main_process() -> bool:
    """Whether this process prints what every rank would print alike (an error line): rank 0 of a started group,
    else the process whose ``RANK`` is 0 or unset (before or without a group)."""
    if active():
        return rank() == 0
    text = os.environ.get("RANK", "").strip()
    return not text.isdigit() or int(text) == 0


def local_rank() -> int:
    return int(os.environ.get("LOCAL_RANK", rank())) if active() else 0


def rank_seed(seed: int, r: int | None = None) -> int:
    """The engine seed of rank ``r`` (default: this process): ``seed`` on rank 0, so a one-process run and rank 0
    of a K-process run play the same games."""
    r = rank() if r is None else r
    return int(seed) + RANK_SEED_STRIDE * r


def multi_gpu_cfg() -> dict | None:
    """RSL-RL's ``multi_gpu`` configuration of this process (None alone): PPO then averages the gradients of
    every mini-batch over the ranks, averages the adaptive schedule's KL and takes rank 0's learning rate."""
    if not active():
        return None
    return {"global_rank": rank(), "local_rank": local_rank(), "world_size": world_size()}


def all_reduce_sum(t: torch.Tensor) -> torch.Tensor:
    """``t`` summed over the ranks, in place (``t`` on this rank's device); ``t`` as it is alone."""
    if active():
        dist.all_reduce(t, op=dist.ReduceOp.SUM)
    return t


def broadcast_object(obj, src: int = 0):
    """Rank ``src``'s ``obj`` on every rank (picklable; e.g. a run directory named from the clock)."""
    if not active():
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src=src)
    return box[0]


def all_gather_objects(obj) -> list:
    """Every rank's ``obj`` in rank order (``[obj]`` alone)."""
    if not active():
        return [obj]
    out = [None] * world_size()
    dist.all_gather_object(out, obj)
    return out


def barrier() -> None:
    if active():
        dist.barrier()


def my_share(n: int) -> list[int]:
    """The jobs ``0..n-1`` this rank runs: every ``world_size()``-th from its rank (all of them alone)."""
    return list(range(rank(), n, world_size()))
