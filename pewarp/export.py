"""Export the trained actors of a run to TorchScript and ONNX, each with a ``policy.json`` contract.

For each side, ``<out>/<side>/`` receives:

- ``policy.pt``: TorchScript of RSL-RL's ``MLPModel.as_jit()`` (observation normalizer baked in,
  deterministic mean actions), input float32 [batch, obs_dim], output [batch, 3]; for a SAC run
  (``train.algo: sac``) of ``pewarp.rl.sac.SACActor.as_jit()``, the tanh mean of its Gaussian, skrl's
  running scaler baked in;
- ``policy.onnx``: ONNX (opset 18) of ``MLPModel.as_onnx()``, input ``obs``, output ``actions``, dynamic batch;
- ``policy.json``: the contract read by ``pewarp.inference``: task, domain, config hash, observation
  layout (name, unit, scale of every column, mirroring the kernel's ``obs_value``), the meaning and
  scaling of the actions, the decision interval, the game parameters needed to build observations,
  the parity of both files with the in-process policy at export time, and the versions used.

Every file is written to a temporary name and renamed; ``policy.json`` is written last.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import math
import os
import time
import warnings

import numpy as np
import torch
from tensordict import TensorDict

from pewarp import inference as I
from pewarp.checkpoint import actor_from_checkpoint, load_checkpoint
from pewarp.config import ConfigError, config_hash
from pewarp.dynamics import get_rules, unit_axis
from pewarp.game.spec import horizon_steps
from pewarp.rl.sac import algo_of
from pewarp.rl.vecenv import SIDES

PARITY_TOL = 1e-5


class ExportError(RuntimeError):
    """An export could not be made or failed its parity check."""


# ---------------------------------------------------------------------------------------------------- actors
def load_actor(ckpt: dict, side: str):
    """The actor of one side of a checkpoint on the CPU, frozen (``pewarp.checkpoint.actor_from_checkpoint``)."""
    return actor_from_checkpoint(ckpt, side, "cpu")


# ---------------------------------------------------------------------------------------------------- contract
def game_section(cfg: dict) -> dict:
    """The game parameters an observation is built from, in the domain's kernel units."""
    g, cur = cfg["game"], cfg["curriculum"]
    horizon = horizon_steps(cfg)

    def cone(i):
        return {"L": cur["L"][i], "theta": math.radians(cur["theta"][i]), "tp": cur["tp"][i]}

    return {
        "domain": cfg["domain"],
        "units": dict(get_rules(cfg["domain"]).UNITS),
        "num_pursuers": g["num_pursuers"],
        "num_obstacles": cfg["obstacles"]["count"],
        "own_offset": bool(get_rules(cfg["domain"]).BOUNDED),
        "pos_scale": g["pos_scale"],
        "vel_scale": g["vel_scale"],
        "decision_interval": g["decision_interval"],
        "horizon_steps": horizon,
        "cone_axis": list(unit_axis(g["cone_axis"])),
        **get_rules(cfg["domain"]).contract(cfg),  # the domain's own values (orbit: keepin_radius; drone: arena, ...)
        "curriculum": {"enabled": cur["enabled"], "initial": cone(0), "final": cone(1),
                       "note": "L in kernel distance units, theta in rad, tp in s; evaluation uses the final values"},
    }


def action_section(cfg: dict, side: str) -> dict:
    g = cfg["game"]
    u_max = g["pursuer_u_max"] if side == "pursuer" else g["evader_u_max"]
    d = get_rules(cfg["domain"]).action_description(u_max)
    out = {"dim": 3, "kind": d["kind"], "unit": d["unit"], "u_max": u_max,
           "unit_to_kernel_divisor": d["unit_to_kernel_divisor"], "frame": d["frame"], "meaning": d["meaning"],
           "formula": "u = u_max * a; if |u| > u_max: u *= u_max / |u|"}
    if side == "pursuer" and g["safety_filter"]:  # part of what the policy was trained to fly with
        out["safety_filter"] = {"brake_frac": g["safety_brake_frac"], "margin": g["safety_margin"],
                                "d_safe_pp": g["d_safe_pp"], "d_safe_pe": g["d_safe_pe"],
                                "evader_motion": g["safety_evader_motion"],
                                "note": "training passed every command u through this filter before applying it "
                                        "(game.safety_filter, docs/DESIGN.md); fly the policy behind the same filter"}
    return out


def versions() -> dict:
    import importlib.metadata as md

    import pewarp

    out = {"pewarp": pewarp.__version__, "torch": torch.__version__, "python": ".".join(map(str, __import__("sys").version_info[:3]))}
    for dist, key in (("rsl-rl-lib", "rsl-rl-lib"), ("warp-lang", "warp"), ("onnx", "onnx"), ("onnxruntime", "onnxruntime")):
        try:
            out[key] = md.version(dist)
        except md.PackageNotFoundError:
            out[key] = None
    return out


def make_contract(cfg: dict, side: str, obs_dim: int | None = None) -> dict:
    """The policy.json body of one side (without files, source and parity, which export adds)."""
    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    game = game_section(cfg)
    cols = I.observation_layout(side, game)
    if obs_dim is not None and obs_dim != len(cols):
        raise ExportError(f"the checkpoint's policy takes {obs_dim} inputs, this pewarp's observation layout of "
                          f"task '{cfg['task']}' has {len(cols)}: the layout changed since training")
    rows = (f"one row per pursuer (G * {game['num_pursuers']} rows, row g * n + i = pursuer i of game g); "
            "the pursuers share this policy") if side == "pursuer" else "one row per game"
    return {
        "format": I.FORMAT,
        "format_version": I.FORMAT_VERSION,
        "side": side,
        "task": cfg["task"],
        "domain": cfg["domain"],
        "description": cfg.get("description", ""),
        "config_hash": config_hash(cfg),
        "observation": {"dim": len(cols), "dtype": "float32", "rows": rows, "layout_version": I.LAYOUT_VERSION,
                        "layout_hash": I.layout_hash(cols),
                        "value": "obs[c] = (raw - offset) / scale (offset 0 unless given), then min(., clip_max)",
                        "normalization": "the policy's running observation normalizer is baked into the model",
                        "columns": cols},
        "action": action_section(cfg, side),
        "decision_interval": {"value": cfg["game"]["decision_interval"], "unit": "s"},
        "game": game,
    }


# ---------------------------------------------------------------------------------------------------- writing
def _atomic(path: str, write) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _write_jit(actor, path: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit is deprecated in recent torch
        scripted = torch.jit.script(actor.as_jit().to("cpu").eval())
        _atomic(path, scripted.save)


def _write_onnx(actor, path: str) -> None:
    model = actor.as_onnx(verbose=False).to("cpu").eval()

    def write(tmp):
        quiet = [logging.getLogger(n) for n in ("torch.onnx", "torch.export", "torch._dynamo", "torch.fx")]
        levels = [lg.level for lg in quiet]
        try:
            for lg in quiet:
                lg.setLevel(logging.ERROR)
            with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
                warnings.simplefilter("ignore")
                torch.onnx.export(model, model.get_dummy_inputs(), tmp, export_params=True, opset_version=18,
                                  input_names=model.input_names, output_names=model.output_names,
                                  dynamic_shapes={"x": {0: torch.export.Dim.DYNAMIC}}, external_data=False,
                                  verbose=False)
        finally:
            for lg, lv in zip(quiet, levels):
                lg.setLevel(lv)

    _atomic(path, write)


def _write_json(obj: dict, path: str) -> None:
    def write(tmp):
        with open(tmp, "w") as f:
            json.dump(obj, f, indent=2)
            f.write("\n")

    _atomic(path, write)


def parity_observations(actor, n: int = 256, seed: int = 0) -> torch.Tensor:
    """Random observations around the normalizer's statistics (raw N(0, 3^2) without a normalizer)."""
    gen = torch.Generator().manual_seed(seed)
    D = actor.obs_dim
    z = torch.randn(n, D, generator=gen)
    norm = actor.obs_normalizer
    if hasattr(norm, "_mean"):
        return norm._mean.reshape(1, D) + 2.0 * z * norm._std.reshape(1, D)
    if hasattr(norm, "running_mean"):  # skrl's RunningStandardScaler (a SAC actor)
        mean, var = norm.running_mean.float().reshape(1, D), norm.running_variance.float().reshape(1, D)
        return mean + 2.0 * z * var.sqrt()
    return 3.0 * z


def check_parity(actor, folder: str, obs: torch.Tensor | None = None) -> dict:
    """Max abs difference of the TorchScript and ONNX files from the in-process actor."""
    obs = parity_observations(actor) if obs is None else obs
    with torch.inference_mode():
        ref = actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]])).numpy()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            jit = torch.jit.load(os.path.join(folder, "policy.pt"), map_location="cpu")
        out = {"torchscript": float(np.abs(jit(obs).numpy() - ref).max())}
    try:
        import onnxruntime as ort
    except ImportError:
        out["onnx"] = None
    else:
        sess = ort.InferenceSession(os.path.join(folder, "policy.onnx"), providers=["CPUExecutionProvider"])
        out["onnx"] = float(np.abs(sess.run(None, {"obs": obs.numpy()})[0] - ref).max())
    out["samples"] = int(obs.shape[0])
    return out


def export_side(ckpt: dict, side: str, out_dir: str, source: dict | None = None, tol: float = PARITY_TOL) -> dict:
    """Export one side of a loaded checkpoint to ``out_dir`` (created); returns its contract."""
    contract = make_contract(ckpt["cfg"], side, ckpt["obs_dim"])
    actor = load_actor(ckpt, side)
    os.makedirs(out_dir, exist_ok=True)
    jit_path, onnx_path = os.path.join(out_dir, "policy.pt"), os.path.join(out_dir, "policy.onnx")
    _write_jit(actor, jit_path)
    _write_onnx(actor, onnx_path)
    parity = check_parity(actor, out_dir)
    bad = {k: v for k, v in parity.items() if k != "samples" and v is not None and not v < tol}
    if bad:
        raise ExportError(f"{out_dir}: exported {side} policy differs from the in-process one: "
                          + ", ".join(f"{k} max abs diff {v:.3g}" for k, v in bad.items()) + f" (tolerance {tol})")
    contract["files"] = {
        "torchscript": {"path": "policy.pt", "sha256": I._sha256(jit_path), "input": "float32 [batch, obs_dim]",
                        "output": "float32 [batch, 3] normalized actions (means)"},
        "onnx": {"path": "policy.onnx", "sha256": I._sha256(onnx_path), "opset": 18, "input": "obs", "output": "actions",
                 "shape": "obs float32 [batch, obs_dim] -> actions float32 [batch, 3], batch dynamic"},
    }
    contract["parity"] = {**parity, "tolerance": tol}
    if ckpt.get("config_hash") not in (None, contract["config_hash"]):
        contract["checkpoint_config_hash"] = ckpt["config_hash"]
    contract["source"] = {**(source or {}), "phase": ckpt.get("phase"), "iterations": ckpt.get("iterations"),
                          "saved_at": ckpt.get("saved_at"), "exported_at": time.time()}
    contract["versions"] = versions()
    if algo_of(ckpt["cfg"]) == "sac":  # the learner that trained it (PPO contracts stay as they were)
        import importlib.metadata as md

        contract["source"]["algo"] = "sac"
        contract["versions"]["skrl"] = md.version("skrl")
    _write_json(contract, os.path.join(out_dir, I.CONTRACT_FILE))
    return contract


def export_run(run: str, out: str | None = None, sides: tuple[str, ...] | list[str] = SIDES,
               checkpoint: str | None = None) -> dict[str, str]:
    """Export the actors of a run directory; returns {side: folder}. Default ``out``: ``run/exported``."""
    if not os.path.isdir(run):
        raise FileNotFoundError(f"{run}: no such run directory")
    for s in sides:
        if s not in SIDES:
            raise ValueError(f"side must be one of {', '.join(SIDES)}, got {s!r}")
    ck_path = os.path.join(run, checkpoint) if checkpoint and not os.path.isabs(checkpoint) else checkpoint
    ck_path = ck_path or os.path.join(run, "checkpoint.pt")
    if not os.path.isfile(ck_path):
        raise FileNotFoundError(f"{ck_path}: no checkpoint there (train the run first, or pass --checkpoint)")
    ckpt = load_checkpoint(ck_path)
    out = out or os.path.join(run, "exported")
    source = {"run_dir": os.path.abspath(run), "checkpoint": os.path.abspath(ck_path)}
    done = {}
    for s in sides:
        folder = os.path.join(out, s)
        export_side(ckpt, s, folder, source)
        done[s] = folder
    return done


__all__ = ["ConfigError", "ExportError", "export_run", "export_side", "load_actor", "make_contract", "check_parity",
           "game_section"]
