"""Checkpoints: saving atomically, loading safely (no code from the file ever runs), rebuilding a side's actor.

Training (``pewarp.selfplay.runner``) writes them; evaluation, export, the league, the exploiter and the interop
wrappers read them through this module only.
"""

from __future__ import annotations

import contextlib
import copy
import glob
import os
import pickle
import zipfile

import torch

from pewarp.config import ConfigError, fill_defaults, resolve
from pewarp.rl.vecenv import SIDES

CHECKPOINT_FORMAT = 1


def frozen(actor: torch.nn.Module) -> torch.nn.Module:
    """A copy of an actor for inference only."""
    m = copy.deepcopy(actor).eval()
    for q in m.parameters():
        q.requires_grad_(False)
    return m


def atomic_save(obj, path: str) -> None:
    """torch.save to a temporary file in the same folder, then rename: a crash never leaves half a file
    under ``path`` (a killed process may leave ``path.tmpPID``, which ``remove_stale_temporaries`` clears)."""
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        torch.save(obj, tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def remove_stale_temporaries(run_dir: str) -> list[str]:
    """Delete the half-written ``*.pt.tmpPID`` files that a killed run left in its directory."""
    stale = glob.glob(os.path.join(glob.escape(run_dir), "*.pt.tmp*"))
    for f in stale:
        with contextlib.suppress(OSError):
            os.remove(f)
    return stale


class CheckpointError(ConfigError):
    """A file is not a checkpoint this pewarp loads; the message (one line) names the file and what is wrong.
    (A ConfigError, so that whatever refuses a bad task file refuses a bad checkpoint the same way.)"""


PLAIN_TYPES = "tensors, numbers, strings, booleans, None, lists, tuples and dicts"


def plain(obj, where: str = "checkpoint"):
    """``obj`` made of plain types only (what ``torch.load(weights_only=True)`` accepts): NumPy scalars and
    arrays become Python numbers and tensors; anything else is a TypeError naming where it is."""
    if obj is None or isinstance(obj, (bool, int, float, str, torch.Tensor)):
        return obj
    if isinstance(obj, dict):
        return {plain(k, where): plain(v, f"{where}[{k!r}]") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        out = [plain(v, f"{where}[{i}]") for i, v in enumerate(obj)]
        return out if isinstance(obj, list) else tuple(out)
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(obj.copy())
    raise TypeError(f"{where}: a {type(obj).__name__} cannot go into a checkpoint (only {PLAIN_TYPES})")


def one_line(e: BaseException) -> str:
    """An exception's message on one line (its type's name where it has none)."""
    return " ".join(str(e).split()) or type(e).__name__


def _read_checkpoint_file(path: str):
    """torch.load of ``path`` with the weights-only unpickler; CheckpointError for any file it cannot read."""
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            head = f.read(4)
    except OSError as e:
        raise CheckpointError(f"{path}: cannot be read: {e.strerror or e}") from e
    if size == 0:
        raise CheckpointError(f"{path}: empty file, not a checkpoint")
    if head != b"PK\x03\x04":
        raise CheckpointError(f"{path}: not a PyTorch checkpoint (torch.save writes a zip archive; this is another "
                              f"kind of file)")
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
    except (zipfile.BadZipFile, OSError, ValueError) as e:
        raise CheckpointError(f"{path}: truncated or corrupt checkpoint (its zip archive is damaged: "
                              f"{one_line(e)})") from e
    if any(n.endswith("/constants.pkl") or "/code/" in n for n in names):
        raise CheckpointError(f"{path}: a TorchScript model (an exported policy.pt?), not a training checkpoint")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        # the weights-only unpickler refused a Python object; its message is long and suggests
        # weights_only=False, which would run the file's code: keep only the reason
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()] or [type(e).__name__]
        why = next((ln for ln in lines if "GLOBAL" in ln or ln.startswith("WeightsUnpickler error")), lines[-1])
        why = why.removeprefix("WeightsUnpickler error:").strip().split(". ")[0].rstrip(".")
        raise CheckpointError(f"{path}: refused: it holds Python objects other than {PLAIN_TYPES}, and loading those "
                              f"could run code from the file ({why})") from e
    except Exception as e:  # torch raises RuntimeError, EOFError, zip and key errors for a damaged archive
        raise CheckpointError(f"{path}: truncated or corrupt checkpoint ({type(e).__name__}: "
                              f"{one_line(e)[:200]})") from e


_CHECKPOINT_KEYS = {"task": str, "domain": str, "cfg": dict, "num_games": int, "seed": int, "obs_dim": int,
                    "critic_dim": int, "phase": int, "iter_in_phase": int, "iterations": dict,
                    "opponent_index": dict, "algs": dict, "pool": dict, "curriculum": dict, "torch_rng": torch.Tensor}


def load_checkpoint(path: str, expect_task: str | None = None) -> dict:
    """Load a checkpoint (a file or a run directory), refusing one of another task or format.

    The file is read with ``torch.load(weights_only=True)``: a checkpoint is a pickle, and the full
    unpickler runs whatever code a file names, so one from somebody else could run anything; the
    weights-only unpickler builds tensors and plain containers only. Every problem (no file, empty,
    truncated, another format, another task, a damaged structure) is a ``CheckpointError`` naming the file.
    """
    if os.path.isdir(path):
        f = os.path.join(path, "checkpoint.pt")
        if not os.path.isfile(f):
            raise CheckpointError(f"{path}: no checkpoint.pt in this directory (not a run directory, or a run "
                                  f"stopped before its first checkpoint)")
        path = f
    elif not os.path.exists(path):
        raise CheckpointError(f"{path}: no such file or directory")
    ckpt = _read_checkpoint_file(path)
    if not isinstance(ckpt, dict) or "format" not in ckpt:
        raise CheckpointError(f"{path}: not a pewarp checkpoint (a {type(ckpt).__name__} without a 'format' key)")
    if ckpt["format"] != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: checkpoint format {ckpt['format']!r}, this pewarp reads format "
                              f"{CHECKPOINT_FORMAT}")
    for key, kind in _CHECKPOINT_KEYS.items():
        if not isinstance(ckpt.get(key), kind):
            raise CheckpointError(f"{path}: damaged checkpoint: '{key}' is missing or not a {kind.__name__}")
    for key in ("algs", "iterations", "opponent_index"):
        if set(ckpt[key]) != set(SIDES):
            raise CheckpointError(f"{path}: damaged checkpoint: '{key}' must have the sides {', '.join(SIDES)}")
    if expect_task is not None and ckpt["task"] != expect_task:
        raise CheckpointError(f"{path}: checkpoint of task '{ckpt['task']}', not '{expect_task}'")
    cfg = ckpt["cfg"]
    fill_defaults(cfg)  # keys added to the schema after the checkpoint was written take their defaults
    try:
        resolve({k: v for k, v in cfg.items() if not str(k).startswith("_")}, f"{path}: stored config")
    except ConfigError as e:
        raise CheckpointError(str(e)) from e
    if cfg["task"] != ckpt["task"]:
        raise CheckpointError(f"{path}: damaged checkpoint: its config is of task '{cfg['task']}', the checkpoint "
                              f"says '{ckpt['task']}'")
    ckpt["_path"] = path
    return ckpt


def load_actor_state(actor: torch.nn.Module, ckpt: dict, side: str, what: str = "actor") -> torch.nn.Module:
    """Load a checkpoint's ``algs[side]["actor_state_dict"]`` into ``actor`` (strictly) and return it frozen
    (eval mode, no gradients). A state that is missing or does not fit is a ``CheckpointError`` naming the
    file: "damaged checkpoint: the <side> <what> does not fit its config (...)"."""
    try:
        actor.load_state_dict(ckpt["algs"][side]["actor_state_dict"], strict=True)
    except (KeyError, TypeError, RuntimeError) as e:
        raise CheckpointError(f"{ckpt.get('_path', 'checkpoint')}: damaged checkpoint: the {side} {what} does not fit "
                              f"its config ({type(e).__name__}: {' '.join(str(e).split())[:200]})") from e
    return frozen(actor)


def actor_from_checkpoint(ckpt: dict, side: str, device: str = "cpu") -> torch.nn.Module:
    """One side's actor of a checkpoint, rebuilt from its config (RSL-RL's ``MLPModel`` with the checkpoint's
    observation sizes, ``pewarp.rl.residual.ResidualMLPModel`` for residual pursuers; of a SAC run, ``train.algo:
    sac``, its ``pewarp.rl.sac.SACActor``), its state loaded, frozen (eval mode, no gradients) on ``device``."""
    from rsl_rl.utils import resolve_class
    from tensordict import TensorDict

    from pewarp.rl.ppo import rsl_train_cfg
    from pewarp.rl.sac import algo_of, make_actor

    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    if algo_of(ckpt["cfg"]) == "sac":
        return load_actor_state(make_actor(ckpt["cfg"], int(ckpt["obs_dim"]), device), ckpt, side, "SAC actor")
    tcfg = rsl_train_cfg(ckpt["cfg"], side)
    cls, kw = resolve_class(dict(tcfg["actor"]))
    dummy = TensorDict({"policy": torch.zeros(1, ckpt["obs_dim"]), "critic": torch.zeros(1, ckpt["critic_dim"])},
                       batch_size=[1])
    actor = cls(dummy, tcfg["obs_groups"], "actor", 3, **kw)
    return load_actor_state(actor, ckpt, side).to(device)
