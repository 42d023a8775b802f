"""Run an exported pewarp policy outside the training stack: NumPy in, NumPy out.

Export a run first (``python train/export.py --run runs/orbit_2v1_full_...``); each side then has a
folder ``exported/<side>/`` holding ``policy.pt`` (TorchScript), ``policy.onnx`` and ``policy.json``
(the contract: task, config hash, observation layout, action scaling, decision interval, versions).
This module needs only NumPy; running a policy needs ``onnxruntime`` (ONNX) or ``torch`` (TorchScript).

Example (orbit_2v1: two pursuers and the evader, the evader still on its reference trajectory)::

    import numpy as np
    from pewarp.inference import load_policy

    # checks the export is of task orbit_2v1 and that its observation layout is the one built here
    pursuer = load_policy("runs/my_run/exported", side="pursuer", expect_task="orbit_2v1")  # ONNX if available
    evader = load_policy("runs/my_run/exported", side="evader", expect_task="orbit_2v1")

    # raw states in the task's kernel units (orbit: Hill frame, km and km/s; drone: m and m/s),
    # agents in index order: pursuers 0..n-1, then the evader
    pos = np.array([[0.0, 0.0, 0.0], [10.0, 5.0, 140.0], [80.0, 70.0, 150.0]])  # [A, 3] (or [G, A, 3])
    vel = np.array([[0.0, 0.0, 0.0], [0.0, -1.5e-3, 0.0], [0.0, -1.2e-2, 0.0]])
    ref_pos = np.array([80.0, 70.0, 150.0])  # the evader's unforced reference position (orbit keep-in)

    obs = pursuer.observation(pos, vel, ref_pos=ref_pos, step=0)  # [n, obs_dim]: one row per pursuer
    a = pursuer.act(obs)                                           # [n, 3] normalized actions (means)
    dv = pursuer.control(a)   # [n, 3] delta-v in m/s for this decision: dv_max * a, norm-clipped to dv_max

    dv_e = evader(pos, vel, ref_pos=ref_pos, step=0)               # observation + act + control at once

    print(pursuer.contract["decision_interval"])  # {'value': 600.0, 'unit': 's'}: apply dv once per interval

The curriculum values (cone length ``L`` in kernel distance units, half-angle ``theta`` in radians)
default to the task's final cone, as in evaluation; pass ``L=`` and ``theta=`` to override. Tasks with
obstacles need ``obstacles=`` ([K, 4] or [G, K, 4]: centre and radius, radius 0 = no obstacle).
"""

from __future__ import annotations

import hashlib
import json
import math
import os

import numpy as np

from pewarp.game import layout

FORMAT = "pewarp-policy"
FORMAT_VERSION = 1
LAYOUT_VERSION = layout.VERSION
"""Version of the observation layout built here (``pewarp.game.layout``, which ``obs_value`` in
``pewarp/game/kernels.py`` writes)."""
SIDES = layout.SIDES
CONTRACT_FILE = "policy.json"



class PolicyContractError(ValueError):
    """An exported policy does not match what the caller expects (task, side, layout or files)."""


# ---------------------------------------------------------------------------------------------------- layout
def _rules(game: dict):
    """The host-side rules of the contract's domain (``pewarp.dynamics.NAME``, NumPy only)."""
    from pewarp.dynamics import get_rules

    try:
        return get_rules(game["domain"])
    except ValueError as e:
        raise PolicyContractError(str(e)) from None


def observation_layout(side: str, game: dict) -> list[dict]:
    """The columns of one side's policy observation, in order: the table ``pewarp.game.layout`` (which the
    kernel's ``obs_value`` writes).

    ``game`` is the ``"game"`` section of a contract (see ``pewarp.export.game_section``). Each column
    has ``name``, ``unit`` (of the raw quantity), ``scale`` (the observation is raw / scale, after
    ``offset`` where given) and a ``description``.
    """
    if side not in SIDES:
        raise PolicyContractError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    n, nob = int(game["num_pursuers"]), int(game["num_obstacles"])
    rules = _rules(game)
    return layout.for_sizes(n, nob, bool(game["own_offset"])).columns(side, game, rules)


def layout_hash(columns: list[dict]) -> str:
    """A short hash of a layout's names, units, scales, offsets and clips (not the descriptions)."""
    key = [[c["name"], c["unit"], float(c["scale"]), float(c.get("offset", 0.0)), c.get("clip_max")] for c in columns]
    return hashlib.sha256(json.dumps(key).encode()).hexdigest()[:12]


def check_layout(contract: dict, where: str = "policy.json") -> None:
    """Refuse a contract whose observation layout is not the one this module builds."""
    obs = contract.get("observation", {})
    if obs.get("layout_version") != LAYOUT_VERSION:
        raise PolicyContractError(
            f"{where}: observation layout version {obs.get('layout_version')!r}, this pewarp builds version "
            f"{LAYOUT_VERSION}: re-export the run with this pewarp version, or use the one that exported it")
    got = obs.get("columns", [])
    want = observation_layout(contract["side"], contract["game"])
    if len(got) != len(want) or obs.get("dim") != len(want):
        raise PolicyContractError(
            f"{where}: observation layout changed: the export has {obs.get('dim')} inputs ({len(got)} columns), "
            f"this pewarp builds {len(want)} for {contract['side']} of task '{contract['task']}'")
    for g, w in zip(got, want):
        for key in ("name", "unit"):
            if g.get(key) != w[key]:
                raise PolicyContractError(
                    f"{where}: observation layout changed at column {w['index']}: {key} {g.get(key)!r} in the export, "
                    f"{w[key]!r} here")
        for key in ("scale", "offset", "clip_max"):
            a, b = g.get(key), w.get(key)
            if (a is None) != (b is None) or (a is not None and not math.isclose(float(a), float(b), rel_tol=1e-9)):
                raise PolicyContractError(
                    f"{where}: observation layout changed at column {w['index']} ({w['name']}): {key} {a!r} in the "
                    f"export, {b!r} from its game parameters")
    if obs.get("layout_hash") != layout_hash(want):
        raise PolicyContractError(f"{where}: observation layout hash {obs.get('layout_hash')!r} does not match "
                                  f"{layout_hash(want)!r}")


# ---------------------------------------------------------------------------------------------------- observation
def _f32(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float32)


def build_observation(contract: dict, pos, vel, ref_pos=None, step=0, L: float | None = None,
                      theta: float | None = None, obstacles=None, side: str | None = None) -> np.ndarray:
    """One side's policy observations from raw states, exactly as the engine's ``obs_value`` builds them.

    pos, vel: [G, A, 3] or [A, 3], agents pursuers 0..n-1 then the evader, in kernel units (orbit: km,
    km/s in the Hill frame; drone: m, m/s). ref_pos: [G, 3] or [3], the evader's unforced reference
    position (orbit only). step: decisions played in the current game (int or [G]). L, theta: the
    curriculum's cone (kernel distance units, radians; default: the task's final cone). obstacles:
    [G, K, 4] or [K, 4] (centre, radius) for tasks with obstacles.
    Returns float32 [G * n, D] for the pursuers (row g * n + i: pursuer i of game g) or [G, D] for the evader.
    """
    side = side or contract["side"]
    game = contract["game"]
    n, nob, rules = int(game["num_pursuers"]), int(game["num_obstacles"]), _rules(game)
    lay = layout.for_sizes(n, nob, bool(game["own_offset"]))
    A = n + 1
    pos, vel = _f32(pos), _f32(vel)
    single = pos.ndim == 2
    if single:
        pos, vel = pos[None], vel[None]
    if pos.ndim != 3 or pos.shape[1:] != (A, 3) or vel.shape != pos.shape:
        raise ValueError(f"pos and vel must have shape [G, {A}, 3] or [{A}, 3] (n={n} pursuers then the evader), "
                         f"got {pos.shape if not single else pos.shape[1:]} and {vel.shape if not single else vel.shape[1:]}")
    G = pos.shape[0]
    ps = np.float32(1.0) / np.float32(game["pos_scale"])
    vs = np.float32(1.0) / np.float32(game["vel_scale"])
    re, ve = pos[:, n], vel[:, n]  # [G, 3]
    # the per-game blocks, [G, width] each
    H = int(game["horizon_steps"])
    step = np.broadcast_to(np.asarray(step, dtype=np.int64).reshape(-1), (G,))
    fin = game["curriculum"]["final"]
    Lv = np.float32(fin["L"] if L is None else L)
    thv = np.float32(fin["theta"] if theta is None else theta)
    per_game = {
        "keepin_offset": rules.keepin_offset(re, None if ref_pos is None else _f32(ref_pos), game),
        "evader_vel": ve * vs,
        "time_left": ((H - step).astype(np.float32) / np.float32(H))[:, None],
        "cone_L": np.full((G, 1), Lv * ps, dtype=np.float32),
        "cone_theta": np.full((G, 1), thv, dtype=np.float32),
        "cone_axis": rules.cone_axis(ve, game),
    }
    # the per-pursuer blocks of agent j, [G, n, 3] each
    per_agent = {"rel_pos": (pos[:, :n] - re[:, None]) * ps, "rel_vel": (vel[:, :n] - ve[:, None]) * vs}
    if side not in SIDES:
        raise PolicyContractError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    slots = np.array(lay.slot_agents(side))  # [r, n]: the pursuer in slot k of row r
    R = slots.shape[0]
    me = pos[:, list(lay.row_agents(side))]  # [G, r, 3] the observing agents
    # the per-row blocks, [G, r, width] each
    per_row = {}
    if lay.has("own_offset"):
        per_row["own_offset"] = rules.keepin_offset(me, None, game).astype(np.float32)
    if lay.has("obstacle_vec"):
        if obstacles is None:
            raise ValueError(f"this task has {nob} obstacles: pass obstacles=[G, K, 4] or [K, 4] (centre, radius)")
        ob = _f32(obstacles)
        ob = np.broadcast_to(ob if ob.ndim == 3 else ob[None], (G,) + ob.shape[-2:])[:, :nob]
        dc = ob[:, None, :, :3] - me[:, :, None]  # [G, r, K, 3]
        dist = np.linalg.norm(dc, axis=3)
        sd = dist - ob[:, None, :, 3]
        sd_m = np.where(ob[:, None, :, 3] > 0, sd, np.float32(np.inf))
        k = np.argmin(sd_m, axis=2)  # the first of equal minima, like the kernel's strict '<'
        best = np.take_along_axis(sd_m, k[..., None], 2)[..., 0]
        dk = np.take_along_axis(dist, k[..., None], 2)[..., 0]
        vk = np.take_along_axis(dc, k[..., None, None], 2)[:, :, 0]
        none = ~np.isfinite(best) | (best > np.float32(1e29))
        fac = np.where(dk > 0, best / np.where(dk > 0, dk, 1), 0)
        vec = np.where(none[..., None], 0, vk * fac[..., None]).astype(np.float32)
        best = np.where(none, np.float32(1e3), best).astype(np.float32)
        per_row["obstacle_vec"] = vec * ps
        per_row["obstacle_dist"] = np.minimum(best * ps, np.float32(layout.OBSTACLE_DIST_CLIP))[..., None]
    # the row in the table's order: the pursuer slots, then the per-game and per-row blocks
    rel = np.concatenate([per_agent[b.key] for b in lay.per_pursuer], axis=2)  # [G, n, slot_width]
    parts = [rel[:, slots].reshape(G, R, lay.slots.stop)]
    for b in lay.shared:
        parts.append(per_row[b.key] if b.key in per_row else np.broadcast_to(per_game[b.key][:, None], (G, R, b.width)))
    rows = np.concatenate(parts, axis=2)
    D = int(contract["observation"]["dim"])
    out = np.ascontiguousarray(rows, dtype=np.float32).reshape(-1, D)
    return out


# ---------------------------------------------------------------------------------------------------- loading
def _sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def find_contract(path: str, side: str | None = None) -> str:
    """The policy.json of ``path``: a policy.json file, a side folder, or an export folder plus ``side``."""
    if os.path.isfile(path):
        return path
    if not os.path.isdir(path):
        raise FileNotFoundError(f"no exported policy at {path}")
    if os.path.isfile(os.path.join(path, CONTRACT_FILE)):
        return os.path.join(path, CONTRACT_FILE)
    if side is None:
        present = [s for s in SIDES if os.path.isfile(os.path.join(path, s, CONTRACT_FILE))]
        raise PolicyContractError(f"{path} holds the exports of {', '.join(present) or 'no side'}: pass side=")
    if side not in SIDES:
        raise PolicyContractError(f"side must be one of {', '.join(SIDES)}, got {side!r}")
    p = os.path.join(path, side, CONTRACT_FILE)
    if not os.path.isfile(p):
        raise FileNotFoundError(f"no {side} export in {path} (expected {p})")
    return p


def load_contract(path: str, side: str | None = None, expect_task: str | None = None,
                  expect_domain: str | None = None, expect_config_hash: str | None = None) -> tuple[dict, str]:
    """Read and check a policy.json; returns (contract, its path)."""
    cpath = find_contract(path, side)
    try:
        with open(cpath) as f:
            c = json.load(f)
    except json.JSONDecodeError as e:
        raise PolicyContractError(f"{cpath}: not valid JSON: {e}") from e
    if not isinstance(c, dict) or c.get("format") != FORMAT:
        raise PolicyContractError(f"{cpath}: not a pewarp policy contract (format '{FORMAT}')")
    if c.get("format_version") != FORMAT_VERSION:
        raise PolicyContractError(f"{cpath}: contract format version {c.get('format_version')!r}, this pewarp reads "
                                  f"{FORMAT_VERSION}")
    if side is not None and c.get("side") != side:
        raise PolicyContractError(f"{cpath}: an export of the {c.get('side')} policy, not the {side}")
    if expect_task is not None and c.get("task") != expect_task:
        raise PolicyContractError(f"{cpath}: policy of task '{c.get('task')}', expected task '{expect_task}'")
    if expect_domain is not None and c.get("domain") != expect_domain:
        raise PolicyContractError(f"{cpath}: policy of domain '{c.get('domain')}', expected '{expect_domain}'")
    if expect_config_hash is not None and c.get("config_hash") != expect_config_hash:
        raise PolicyContractError(f"{cpath}: config hash {c.get('config_hash')} of task '{c.get('task')}', expected "
                                  f"{expect_config_hash} (the task's configuration differs)")
    check_layout(c, cpath)
    return c, cpath


def check_files_of(contract: dict, folder: str) -> None:
    """Every model file the contract lists must be in ``folder`` (a plain name, no path) with its sha256: a
    missing file or one whose hash differs is a ``PolicyContractError``, never a silently skipped check."""
    files = contract.get("files")
    where = os.path.join(folder, CONTRACT_FILE)
    if not isinstance(files, dict) or not files:
        raise PolicyContractError(f"{where}: lists no model files ('files'): not a complete export")
    for kind, f in files.items():
        if not isinstance(f, dict) or not isinstance(f.get("path"), str) or not isinstance(f.get("sha256"), str):
            raise PolicyContractError(f"{where}: the {kind} entry of 'files' needs a path and a sha256")
        name = f["path"]
        if os.path.basename(name) != name or name in ("", ".", ".."):
            raise PolicyContractError(f"{where}: the {kind} file {name!r} must be a file name in the export folder")
        p = os.path.join(folder, name)
        if not os.path.isfile(p):
            raise PolicyContractError(f"{p}: the {kind} file named in policy.json is missing (copy the whole export "
                                      f"folder, or export the run again)")
        if _sha256(p) != f["sha256"]:
            raise PolicyContractError(f"{p}: the {kind} file does not match its policy.json (sha256 differs): "
                                      f"it was replaced or re-exported without its contract")


class ExportedPolicy:
    """An exported policy of one side: builds observations, runs the network, scales the actions."""

    def __init__(self, contract: dict, folder: str, backend: str | None = "auto", check_files: bool = True):
        self.contract = contract
        self.folder = folder
        self.side = contract["side"]
        self.task = contract["task"]
        self.obs_dim = int(contract["observation"]["dim"])
        self.backend = None
        self._run = None
        if check_files:
            check_files_of(contract, folder)
        if backend == "auto":
            try:
                import onnxruntime  # noqa: F401

                backend = "onnx"
            except ImportError:
                backend = "torchscript"
        if backend is not None:
            self._load(backend)

    def _load(self, backend: str) -> None:
        files = self.contract["files"]
        if backend == "onnx":
            try:
                import onnxruntime as ort
            except ImportError as e:
                raise ImportError("backend 'onnx' needs onnxruntime (pip install onnxruntime)") from e
            path = os.path.join(self.folder, files["onnx"]["path"])
            sess = ort.InferenceSession(path, providers=["CPUExecutionProvider"])
            inp = sess.get_inputs()[0]
            if inp.shape[-1] != self.obs_dim:
                raise PolicyContractError(f"{path}: model takes {inp.shape[-1]} inputs, policy.json says {self.obs_dim}")
            name = inp.name

            def run(x):
                return sess.run(None, {name: x})[0]
        elif backend == "torchscript":
            try:
                import torch
            except ImportError as e:
                raise ImportError("backend 'torchscript' needs torch") from e
            path = os.path.join(self.folder, files["torchscript"]["path"])
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit is deprecated in recent torch
                model = torch.jit.load(path, map_location="cpu").eval()

            def run(x):
                with torch.inference_mode():
                    return model(torch.from_numpy(x)).numpy()
        else:
            raise ValueError(f"backend must be 'onnx', 'torchscript', 'auto' or None, got {backend!r}")
        self.backend, self._run = backend, run

    def observation(self, pos, vel, ref_pos=None, step=0, L=None, theta=None, obstacles=None) -> np.ndarray:
        """This side's observations from raw states (see ``build_observation``)."""
        return build_observation(self.contract, pos, vel, ref_pos, step, L, theta, obstacles)

    def act(self, obs) -> np.ndarray:
        """Normalized deterministic actions [rows, 3] for observations [rows, obs_dim] (normalizer baked in)."""
        if self._run is None:
            raise RuntimeError("this policy was loaded without a backend (backend=None)")
        x = np.ascontiguousarray(obs, dtype=np.float32)
        if x.ndim == 1:
            x = x[None]
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(f"observations must have shape [rows, {self.obs_dim}], got {np.shape(obs)}")
        return np.asarray(self._run(x), dtype=np.float32)

    def control(self, actions, kernel_units: bool = False) -> np.ndarray:
        """The applied control: u_max * a, norm-clipped to u_max; NaN/inf rows give zero (as the engine).

        Orbit: delta-v in m/s per decision (km/s with ``kernel_units``); drone: acceleration in m/s^2.
        """
        act = self.contract["action"]
        a = np.asarray(actions, dtype=np.float64)
        u_max = float(act["u_max"])
        bad = ~np.isfinite(a).all(axis=-1, keepdims=True)
        u = np.where(bad, 0.0, a) * u_max
        m = np.linalg.norm(u, axis=-1, keepdims=True)
        u = np.where(m > u_max, u * (u_max / np.where(m > 0, m, 1.0)), u)
        if kernel_units:
            u = u / float(act["unit_to_kernel_divisor"])
        return u

    def __call__(self, pos, vel, ref_pos=None, step=0, L=None, theta=None, obstacles=None, kernel_units=False):
        """Observation, actions and control in one call."""
        return self.control(self.act(self.observation(pos, vel, ref_pos, step, L, theta, obstacles)), kernel_units)


def load_policy(path: str, side: str | None = None, expect_task: str | None = None, backend: str | None = "auto",
                expect_domain: str | None = None, expect_config_hash: str | None = None,
                check_files: bool = True) -> ExportedPolicy:
    """Load an exported policy, checking its contract.

    path: an export folder (with ``side``), a side folder, or a policy.json. expect_task/domain/config_hash:
    refuse an export of anything else. backend: 'onnx', 'torchscript', 'auto' (ONNX when onnxruntime is
    installed) or None (observations and control only). Raises ``PolicyContractError`` for the wrong
    task, side, a changed observation layout or model files that do not match their contract.
    """
    contract, cpath = load_contract(path, side, expect_task, expect_domain, expect_config_hash)
    return ExportedPolicy(contract, os.path.dirname(cpath), backend, check_files)


__all__ = ["ExportedPolicy", "PolicyContractError", "build_observation", "load_contract", "load_policy",
                      "observation_layout", "check_layout", "layout_hash"]
