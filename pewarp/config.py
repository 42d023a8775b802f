"""Task configuration: one YAML file per task in ``tasks/``, validated against a schema.

A task file is a nested mapping. Every key must be known to the schema below (an unknown key is an
error naming the key and the file) and every value must have the right type and lie in its range.
Values left out take the schema default. ``--set key=value`` overrides use dotted keys
(``game.pursuer_u_max=1.5``) and are validated the same way; presets (``presets:`` in the task file)
and ablations are named bundles of such overrides.

A task file may inherit another's values: ``base: NAME`` (a task in the same folder as the file) or
``base: PATH`` (relative to the file). The file's mapping is merged over its base's raw mapping before
validation: a section merges key by key (``train.cuda`` too), ``presets`` merges by preset name, and
everything else is a value that replaces the base's (a list or a preset's whole body included). Bases may
have bases. ``base`` itself is not part of the resolved config (so it leaves ``config_hash`` alone); the
files the values came from are listed in ``_meta["bases"]``, nearest first.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
from collections.abc import Mapping
from typing import Any

import yaml

from pewarp.dynamics import DOMAINS, domains, get_rules
from pewarp.fields import F, Field


def _tasks_dir() -> str:
    """Where the task files are: ``pewarp/_tasks`` inside an installed wheel (``pip install .`` copies the
    top-level ``tasks/`` there as package data, see pyproject.toml), else the ``tasks/`` folder of the
    source checkout this package was imported from (also an editable install)."""
    here = os.path.dirname(os.path.abspath(__file__))
    packaged = os.path.join(here, "_tasks")
    if os.path.isdir(packaged):
        return packaged
    return os.path.join(os.path.dirname(here), "tasks")


TASKS_DIR = _tasks_dir()


class ConfigError(ValueError):
    """A task configuration is invalid; the message names the key and the file."""


_SHARED: dict[str, Any] = {
    "task": F("str", None, doc="task name, equal to the file name"),
    "domain": F("str", None, choices=DOMAINS,  # a live view: domains registered later are valid too
               doc="dynamics module (built in, or registered with pewarp.dynamics.register_domain)"),
    "description": F("str", ""),
    "seed": F("int", 0, 0, 2**31 - 1),
    "game": {
        "num_pursuers": F("int", 2, 1, 7),
        "decision_interval": F("float", 600.0, 1e-3, 1e5, doc="T_d [s]"),
        "substeps": F("int", 10, 1, 1000, doc="integration substeps per decision"),
        "horizon": F("float", 60000.0, 1e-3, 1e8, doc="t_f [s]"),
        "pursuer_u_max": F("float", 2.0, 1e-9, 1e6, doc="orbit: dv_max [m/s per decision]; drone: a_max [m/s^2]"),
        "evader_u_max": F("float", 2.0, 1e-9, 1e6),
        "perturbation": F("float", 0.0, 0.0, 10.0, doc="sigma_a as a fraction of the pursuers' authority"),
        "d_safe_pp": F("float", 1.0, 0.0, 1e6),
        "d_safe_pe": F("float", 1.0, 0.0, 1e6),
        "capture_rule": F("str", "any", choices=("any", "all")),
        "cone_axis": F("vec3", [1.0, 0.0, 0.0], doc="unit axis in the evader frame (drone: fallback axis)"),
        "pos_scale": F("float", 100.0, 1e-9, 1e9, doc="observation scale of positions"),
        "vel_scale": F("float", 0.01, 1e-12, 1e9, doc="observation scale of velocities"),
    },
    "init": {
        "evader": F("vec3", [80.0, 70.0, 150.0]),
        "evader_jitter": F("range2", [0.0, 0.0], 0.0, 1e9, doc="shell radii of the evader's start"),
        "pursuers": F("vec3s", [[0.0, 0.0, 0.0]], doc="nominal start of each pursuer (offsets if relative)"),
        "pursuer_shell": F("range2", [80.0, 120.0], 0.0, 1e9, doc="shell radii around the nominal start"),
        "pursuers_relative_to_evader": F("bool", True),
    },
    "obstacles": {
        "count": F("int", 0, 0, 64),
        "radius": F("range2", [4.0, 8.0], 0.0, 1e9),
        "region_lo": F("vec3", [0.0, 0.0, 0.0]),
        "region_hi": F("vec3", [0.0, 0.0, 0.0]),
        "clearance": F("float", 2.0, 0.0, 1e9, doc="minimum gap to every start position"),
        "c": F("float", 1.0, 0.0, 1e6, doc="R_obstacle = -c exp(-d_obs / scale)"),
        "scale": F("float", 1.0, 1e-9, 1e9),
    },
    "rewards": {
        "lambda_pred": F("float", 1.0, 0.0, 1e6),
        "lambda_term": F("float", 1.0, 0.0, 1e6),
        "lambda_eff": F("float", 1.0, 0.0, 1e6),
        "mu_pred": F("float", 1.0, 0.0, 1e6),
        "mu_term": F("float", 1.0, 0.0, 1e6),
        "mu_eff": F("float", 1.0, 0.0, 1e6),
        "wd_pred": F("float", 0.5, 0.0, 1e6),
        "wa_pred": F("float", 0.5, 0.0, 1e6),
        "k_L": F("float", 5.0, 0.0, 1e6),
        "k_theta": F("float", 5.0, 0.0, 1e6),
        "phi": F("float", 200.0, 0.0, 1e9),
        "psi": F("float", 100.0, 0.0, 1e9),
        "wd_term": F("float", 0.5, 0.0, 1e6),
        "wa_term": F("float", 0.5, 0.0, 1e6),
        "beta": F("float", 0.01, 0.0, 1e6),
        "crash_penalty": F("float", 200.0, 0.0, 1e9, doc="pursuers colliding with each other or crashing"),
        "pe_collision_penalty": F("float", 200.0, 0.0, 1e9, doc="a pursuer within d_safe_pe of the evader"),
        "terminal_error_max": F("float", 5.0, 0.0, 1e6, doc="the failure branch is -psi min(err, terminal_error_max): "
                                "a bound on the worst terminal value, which the fault rule needs"),
        "evader_fault_penalty": F("float", 0.0, 0.0, 1e9, doc="extra terminal penalty for the evader when it ends the "
                                  "game by its own fault (the pursuers' crash_penalty for the evader)"),
        "capture_charge": F("bool", False, doc="a captured evader also pays its largest per-decision loss for every "
                            "decision the game had left, so that a later capture never costs it more than an earlier one"),
    },
    "curriculum": {
        "enabled": F("bool", True),
        "by": F("str", "iterations", choices=("iterations", "games"),
                doc="what moves the curriculum: the run's PPO iterations (until) or games ended (episodes)"),
        "until": F("float", 0.5, 1e-6, 1.0, doc="by iterations: fraction of the run's iterations at which the final "
                   "values are reached"),
        "episodes": F("int", 60000, 1, 10**12, doc="by games: N, games ended across the batch"),
        "L": F("pair", [100.0, 50.0], 1e-9, 1e9, doc="[initial, final] generatrix length"),
        "theta": F("pair", [60.0, 30.0], 1e-6, 180.0, doc="[deg]"),
        "tp": F("pair", [600.0, 1200.0], 0.0, 1e8, doc="[s]"),
        "obstacle_radius": F("pair", [1.0, 1.0], 1e-3, 1.0, doc="[initial, final] fraction of each obstacle's drawn "
                             "radius (obstacles.radius) at a game's start; evaluation uses the final one"),
    },
    "presets": F("presets", {}),
    "train": {
        "num_games": F("int", 512, 1, 1 << 24),
        "num_steps_per_env": F("int", 50, 1, 100000),
        "phases": F("int", 4, 1, 100000),
        "iterations": F("int", 10, 1, 10**7, doc="PPO iterations per self-play phase"),
        "save_interval": F("int", 5, 1, 10**7, doc="iterations between checkpoints inside a phase"),
        "algo": F("str", "ppo", choices=("ppo", "sac"),
                  doc="the learner of both sides: ppo (RSL-RL, the ppo: section) or sac (skrl's Soft Actor-Critic, "
                      "the sac: section; the paper's SAC baseline); the same self-play schedule either way"),
        "cuda": {  # what a CUDA device uses instead, unless the command line says otherwise; no default:
            # every task file states its GPU sizes, so a task never runs silently at another task's scale
            "num_games": F("int", None, 1, 1 << 24),
            "phases": F("int", None, 1, 100000),
            "iterations": F("int", None, 1, 10**7),
        },
    },
    "selfplay": {
        "mode": F("str", "alternating", choices=("alternating", "simultaneous")),
        "first_side": F("str", "pursuer", choices=("pursuer", "evader")),
        "latest_prob": F("float", 0.8, 0.0, 1.0, doc="probability of the opponent's latest snapshot"),
        "pool_size": F("int", 16, 1, 10000),
        "opponent_sampling": F("str", "latest", choices=("latest", "pfsp"),
                               doc="how an older snapshot is drawn when the latest is not (1 - latest_prob): latest: "
                               "uniformly; pfsp: prioritized fictitious self-play, in proportion to (1 - x)^2 with x "
                               "the learner's win rate against it (pewarp.selfplay.pool), so that the pool keeps "
                               "offering the opponents the learner still loses to instead of ones it beats anyway"),
        "opponent_actions": F("str", "stochastic", choices=("stochastic", "deterministic"),
                              doc="a frozen opponent samples its actions or plays its policy's mean"),
        "warmup_iterations": F("int", 0, 0, 10**7, doc="pursuer PPO iterations against the pursuer anchors alone, "
                               "before self-play (alternating mode)"),
        "imitation_iterations": F("int", 0, 0, 10**6, doc="rollouts of the imitation teacher cloned into the pursuers' "
                                  "actor and critic before the warm-up (pewarp.selfplay.imitation; PPO, alternating)"),
        "imitation_learning_rate": F("float", 1e-3, 1e-8, 1.0, doc="Adam step size of the imitation's regression "
                                     "(an optimizer of its own: PPO's starts fresh after it)"),
        "imitation_dagger_iterations": F("int", 0, 0, 10**7, doc="the first warm-up iterations after whose PPO update "
                                         "the actor is also regressed onto the teacher's actions at the rollout's "
                                         "own states (DAgger, pewarp.selfplay.imitation.dagger_step)"),
        "teacher_loss_coef": F("float", 0.0, 0.0, 1e4, doc="weight of the squared error between the pursuers' mean "
                               "action and the imitation teacher's action at the rollout's own states, added to "
                               "PPO's loss in every pursuer update (pewarp.selfplay.imitation.TeacherLoss)"),
        "teacher_loss_iterations": F("int", 0, 0, 10**7, doc="pursuer PPO iterations over which teacher_loss_coef "
                                     "fades linearly to zero; 0: held for the whole run"),
        "imitation_teacher": F("str", "guidance", doc="the scripted pursuer whose actions the imitation clones and "
                               "the teacher loss follows: a reference spec without the 'ref:' (guidance, pursuit, cw, "
                               "with parameters: cw(aim_by=team); pewarp.opponents.reference_spec)"),
        "pool_slots": F("int", 1, 1, 4096, doc="equal shares of a phase's games not played by an anchor, each played "
                        "by one pool snapshot: the latest main one owns round(latest_prob x slots) of them, older "
                        "snapshots (exploiters included) drawn by opponent_sampling the rest, all evaluated in one "
                        "batched call (pewarp.selfplay.stacked); 1: one snapshot per phase, the latest with "
                        "probability latest_prob"),
        "exploiter_iterations": F("int", 0, 0, 10**6, doc="PPO iterations of an exploiter phase: a fresh learner of an "
                                  "exploiter side trained against the other side's latest main policy alone, then "
                                  "added to its side's pool (pewarp.selfplay.runner.schedule); 0: no exploiters"),
        "exploiter_sides": F("names", ["evader"], choices=("pursuer", "evader"),
                             doc="the sides that get exploiter phases (each against the other side's main policy)"),
        "exploiter_every": F("int", 1, 1, 10**6, doc="an exploiter phase after every this many phases of the side it "
                             "exploits (the warm-up counts as the pursuers')"),
        "exploiter_init": F("str", "fresh", choices=("fresh", "main"),
                            doc="an exploiter starts from fresh weights (as a best response of train/eval.py --exploit "
                            "does) or from a copy of its side's main learner"),
        "anchor_prob": F("float", 0.0, 0.0, 1.0, doc="fraction of a phase's games in which the learner faces a "
                         "scripted anchor instead of the pool snapshot (alternating mode)"),
        "pursuer_anchors": F("laws", ["idle", "flee"], choices=("idle", "flee"),
                             doc="scripted evaders the pursuers train against, in equal shares: reference specs "
                             "without 'ref:' (idle, flee, or with parameters: flee(margin=0.3))"),
        "evader_anchors": F("laws", ["guidance"], choices=("guidance", "idle"),
                            doc="scripted pursuers the evader trains against, in equal shares (guidance, idle, or "
                            "with parameters: guidance(mates=true))"),
    },
    "ppo": {
        "learning_rate": F("float", 1e-4, 1e-8, 1.0),
        "gamma": F("float", 0.99, 0.0, 1.0),
        "lam": F("float", 0.95, 0.0, 1.0),
        "clip_param": F("float", 0.2, 0.0, 10.0),
        "num_learning_epochs": F("int", 10, 1, 1000),
        "num_mini_batches": F("int", 4, 1, 100000),
        "entropy_coef": F("float", 0.0, 0.0, 10.0),
        "value_loss_coef": F("float", 1.0, 0.0, 100.0),
        "max_grad_norm": F("float", 1.0, 0.0, 1e6),
        "schedule": F("str", "fixed", choices=("fixed", "adaptive")),
        "desired_kl": F("float", 0.01, 0.0, 10.0),
        "use_clipped_value_loss": F("bool", True, doc="RSL-RL's value clipping: the critic moves at most clip_param per update"),
        "reward_scale": F("float", 1.0, 1e-9, 1e9, doc="factor on the rewards the learners see (logs stay in game units)"),
    },
    "sac": {  # train.algo: sac. skrl's SAC (pewarp/rl/sac.py); the networks are the policy: section's
        "actor_learning_rate": F("float", 3e-4, 1e-8, 1.0, doc="Adam step size of the actor; 3e-4 is SAC's published "
                                 "setting (Haarnoja et al. 2018, Table 1) and skrl's examples'"),
        "critic_learning_rate": F("float", 3e-4, 1e-8, 1.0, doc="Adam step size of the twin Q critics; 3e-4 as above"),
        "alpha_learning_rate": F("float", 3e-4, 1e-8, 1.0, doc="Adam step size of log alpha, the entropy coefficient; "
                                 "3e-4 as above"),
        "gamma": F("float", 0.99, 0.0, 1.0, doc="discount per decision; PPO's 0.99 (Table 3), so that both methods "
                   "optimize the same return"),
        "tau": F("float", 0.005, 0.0, 1.0, doc="Polyak factor per gradient step of the target critics "
                 "(target <- tau critic + (1 - tau) target); 0.005 as published"),
        "batch_size": F("int", 1024, 1, 1 << 24, doc="[transitions] sampled from the replay memory per gradient "
                        "step; 1024 rather than the published 256: a batch of games gives thousands of transitions "
                        "per decision, and the CPU cost of a step grows slower than its batch"),
        "buffer_decisions": F("int", 200, 1, 10**7, doc="[decisions per row] replay memory length: it keeps the last "
                              "buffer_decisions decisions of every row (games x agents of the side), i.e. rows x "
                              "buffer_decisions transitions, so one value fits 64 CPU games and 16,384 GPU games; "
                              "200 = two whole orbit games (100 decisions), ~90 MB for the pursuers of 512 orbit_2v1 "
                              "games (432 bytes per transition)"),
        "gradient_steps": F("float", 1.0, 1e-6, 1000.0, doc="[per decision] gradient steps per env step (one "
                            "decision of every game); they run after each rollout, round(gradient_steps x "
                            "train.num_steps_per_env) of them, because rollouts are collected without autograd"),
        "target_entropy": F("float", -3.0, -1000.0, 1000.0, doc="[nats] entropy that the learned alpha holds the "
                            "policy at; -3 = -dim(action), the published heuristic: for this untransformed 3-D "
                            "Gaussian a standard deviation of ~0.09 of the control authority per axis"),
        "initial_alpha": F("float", 0.2, 1e-8, 1e6, doc="entropy coefficient before it is learned; skrl's default"),
        "max_grad_norm": F("float", 0.0, 0.0, 1e6, doc="clip of the gradients' global norm per network; 0: no clip, "
                           "as published"),
        "reward_scale": F("float", 1.0, 1e-9, 1e9, doc="factor on the rewards the SAC learners store (logs stay in "
                          "game units), as ppo.reward_scale"),
    },
    "policy": {
        "hidden_dims": F("ints", [256, 256, 128], 1, 65536),
        "activation": F("str", "relu", choices=("relu", "elu", "tanh", "selu", "lrelu")),
        "init_std": F("float", 0.5, 1e-6, 100.0),
        "output_gain": F("float", 1.0, 0.0, 10.0, doc="factor on the actor's initial output-layer weights (bias zeroed "
                         "unless 1): 0.01 makes an untrained policy's mean action almost zero"),
        "obs_normalization": F("bool", True),
    },
    "eval": {
        "num_games": F("int", 1000, 1, 1 << 24),
        "seed": F("int", 12345, 0, 2**31 - 1),
    },
}


class _Schema(Mapping):
    """The schema: the shared sections above, then every known domain's own section (its ``CONFIG``, named after it),
    a live view, so that a domain registered later (``pewarp.dynamics.register_domain``) has its section too."""

    def _sections(self) -> dict:
        out = dict(_SHARED)
        for name in domains():
            out[name] = get_rules(name).CONFIG
        return out

    def __getitem__(self, key):
        return self._sections()[key]

    def __iter__(self):
        return iter(self._sections())

    def __len__(self) -> int:
        return len(self._sections())

    def __contains__(self, key) -> bool:
        return key in _SHARED or key in DOMAINS


SCHEMA = _Schema()

ABLATIONS = {
    # Table 5. "baseline": no curriculum, reward on the current state error (t_p = 0);
    # "cl": curriculum on the cone only; "pred": prediction reward, fixed final cone; "full": as the task.
    "baseline": {"curriculum.enabled": False, "curriculum.tp": [0.0, 0.0]},
    "cl": {"curriculum.tp": [0.0, 0.0]},
    "pred": {"curriculum.enabled": False},
    "full": {},
}


def _check(field: Field, value: Any, key: str, src: str) -> Any:
    def err(msg: str) -> ConfigError:
        return ConfigError(f"{src}: key '{key}': {msg} (got {value!r})")

    def num(v: Any, integer: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise err("expected a number")
        if integer and not isinstance(v, int):
            raise err("expected an integer")
        if not math.isfinite(v):
            raise err("must be finite")
        if field.lo is not None and v < field.lo:
            raise err(f"must be >= {field.lo}")
        if field.hi is not None and v > field.hi:
            raise err(f"must be <= {field.hi}")
        return v if integer else float(v)

    k = field.kind
    if k == "int":
        return num(value, integer=True)
    if k == "float":
        return num(value)
    if k == "bool":
        if not isinstance(value, bool):
            raise err("expected true or false")
        return value
    if k == "str":
        if not isinstance(value, str):
            raise err("expected a string")
        if field.choices and value not in field.choices:
            raise err(f"must be one of {', '.join(field.choices)}")
        return value
    if k == "vec3":
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise err("expected a list of 3 numbers")
        return [float(num(v)) for v in value]
    if k == "vec3s":
        if not isinstance(value, (list, tuple)) or not value:
            raise err("expected a non-empty list of [x, y, z]")
        return [_check(Field("vec3", None), v, key, src) for v in value]
    if k in ("pair", "range2"):
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise err("expected a list of 2 numbers")
        out = [num(v) for v in value]
        if k == "range2" and out[0] > out[1]:
            raise err("expected [min, max] with min <= max")
        return out
    if k == "ints":
        if not isinstance(value, (list, tuple)) or not value:
            raise err("expected a non-empty list of integers")
        return [int(num(v, integer=True)) for v in value]
    if k == "names":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise err("expected a list of names")
        bad = [v for v in value if field.choices and v not in field.choices]
        if bad:
            raise err(f"unknown name {bad[0]!r}: valid are {', '.join(field.choices)}")
        return list(value)
    if k == "laws":  # reference specs without 'ref:' whose law is one of the choices
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise err("expected a list of scripted laws")
        from pewarp.opponents import reference_spec

        for v in value:
            try:
                name = reference_spec("ref:" + v)[0]
            except ValueError as e:
                raise err(str(e)) from None
            if field.choices and name not in field.choices:
                raise err(f"unknown name {v!r}: valid are {', '.join(field.choices)}")
        return [v.replace(" ", "") for v in value]
    if k == "presets":
        if not isinstance(value, dict):
            raise err("expected a mapping of preset name to {dotted.key: value}")
        for name, body in value.items():
            where = f"{key}.{name}"
            if not isinstance(body, dict):
                raise ConfigError(f"{src}: key '{where}': expected a mapping of dotted.key: value (got {body!r})")
            for dotted, v in body.items():
                _check(schema_field(dotted, src, where), v, f"{where}.{dotted}", src)
        return value
    raise AssertionError(k)


def schema_field(key: Any, src: str, where: str | None = None) -> Field:
    """The schema field of a dotted key (``game.pursuer_u_max``); ConfigError for a key the schema does not know
    or one that names a section."""
    node: Any = SCHEMA
    parts = key.split(".") if isinstance(key, str) else [None]
    inside = f" in '{where}'" if where else ""
    for part in parts:
        if not isinstance(node, Mapping) or part not in node:
            raise ConfigError(f"{src}: unknown key '{key}'{inside}")
        node = node[part]
    if isinstance(node, Mapping):
        raise ConfigError(f"{src}: key '{key}'{inside} is a section, not a value")
    return node


def _unknown_key(schema: dict, key: Any, src: str, prefix: str) -> ConfigError:
    valid = ", ".join(sorted(list(schema) + (["base"] if schema is SCHEMA else [])))
    return ConfigError(f"{src}: unknown key '{prefix}{key}' (valid keys here: {valid})")


def _validate(schema: dict, data: dict, src: str, prefix: str = "") -> dict:
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: key '{prefix.rstrip('.') or '<root>'}': expected a mapping")
    out = {}
    if schema is SCHEMA and "domain" in data:  # the domain first: it says which domain section is valid
        _check(schema["domain"], data["domain"], "domain", src)
    for key in data:
        if key not in schema:
            raise _unknown_key(schema, key, src, prefix)
    for key, field in schema.items():
        if isinstance(field, dict):
            sub = data.get(key)  # an absent or empty (null) section takes its defaults; 0, "" or [] are errors
            out[key] = _validate(field, {} if sub is None else sub, src, f"{prefix}{key}.")
        elif key in data:
            out[key] = _check(field, data[key], prefix + key, src)
        else:
            if field.default is None:
                raise ConfigError(f"{src}: missing required key '{prefix}{key}'")
            out[key] = copy.deepcopy(field.default)
    return out


RETIRED = {
    # key: why it went (a task file that still sets it is refused with this reason; a stored config drops it)
    "rewards.keepin_win": "paying the pursuers for the evader's own fault taught them to steer a frozen evader out "
                          "of its zone instead of capturing it; the fault rule replaced it",
    "train.cuda.curriculum_episodes": "the curriculum follows the run's iterations (curriculum.by, curriculum.until) "
                                      "at every size",
}


def _retired_in(data: dict):
    """(section, name, dotted key, reason) of every retired key present in a nested mapping."""
    for key, why in RETIRED.items():
        *path, name = key.split(".")
        node = data
        for part in path:
            node = node.get(part) if isinstance(node, dict) else None
        if isinstance(node, dict) and name in node:
            yield node, name, key, why


def _check_retired(data: dict, src: str) -> None:
    for _, _, key, why in _retired_in(data):
        raise ConfigError(f"{src}: key '{key}' was retired: {why}")


def drop_retired(cfg: dict) -> dict:
    """Remove retired keys from a stored config (a checkpoint written before they went)."""
    for node, name, _, _ in list(_retired_in(cfg)):
        del node[name]
    return cfg


def fill_defaults(cfg: dict, schema: dict = SCHEMA) -> dict:
    """Add the schema default of every key missing from a stored, once-validated config (one written
    by an older version, e.g. in a checkpoint) and drop retired keys; present values are kept as they are."""
    if schema is SCHEMA:
        drop_retired(cfg)
    for key, field in schema.items():
        if isinstance(field, dict):
            fill_defaults(cfg.setdefault(key, {}), field)
        elif key not in cfg and field.default is not None:
            cfg[key] = copy.deepcopy(field.default)
    return cfg


def _semantic_checks(cfg: dict, src: str) -> None:
    sp = cfg["selfplay"]
    uses_teacher = [f"selfplay.{k}" for k in ("imitation_iterations", "imitation_dagger_iterations", "teacher_loss_coef")
                    if sp[k] > 0]
    imitation = bool(uses_teacher)
    for side in ("pursuer", "evader"):
        # the keys that make this side meet anchors (the imitation stage's rollouts play the warm-up's anchors;
        # the teacher loss alone does not need them)
        keys = ("anchor_prob",) + (("warmup_iterations", "imitation_iterations", "imitation_dagger_iterations")
                                   if side == "pursuer" else ())
        asks = [k for k in keys if sp[k] > 0]
        if asks and not sp[f"{side}_anchors"]:
            raise ConfigError(f"{src}: key 'selfplay.{side}_anchors': empty, but "
                              f"{', '.join('selfplay.' + k for k in asks)} asks for anchors")
    from pewarp.opponents import REFERENCE, make_reference, reference_spec

    try:
        name = reference_spec("ref:" + sp["imitation_teacher"])[0]
    except ValueError as e:
        raise ConfigError(f"{src}: key 'selfplay.imitation_teacher': {e}") from None
    if REFERENCE[name][0] != "pursuer":
        raise ConfigError(f"{src}: key 'selfplay.imitation_teacher': ref:{name} is no scripted pursuer (valid: "
                          f"{', '.join(k for k, (side, _) in REFERENCE.items() if side == 'pursuer')})")
    if imitation:
        if sp["mode"] != "alternating" or cfg["train"]["algo"] != "ppo":
            raise ConfigError(f"{src}: key '{uses_teacher[0]}': the imitation teacher's stage and loss need "
                              f"selfplay.mode: alternating and train.algo: ppo")
        try:  # the teacher's maker says whether it can fly this domain's pursuers (CW needs orbital motion, ...)
            make_reference(name, "pursuer", cfg, **reference_spec("ref:" + sp["imitation_teacher"])[1])
        except ValueError as e:
            raise ConfigError(f"{src}: key 'selfplay.imitation_teacher': ref:{sp['imitation_teacher']}: {e}") from None
    if (sp["exploiter_iterations"] > 0 or sp["pool_slots"] > 1) and sp["mode"] != "alternating":
        key = "exploiter_iterations" if sp["exploiter_iterations"] > 0 else "pool_slots"
        raise ConfigError(f"{src}: key 'selfplay.{key}': exploiters and pool slots need selfplay.mode: alternating")
    g = cfg["game"]
    n = g["num_pursuers"]
    if len(cfg["init"]["pursuers"]) not in (1, n):
        raise ConfigError(
            f"{src}: key 'init.pursuers': expected 1 or game.num_pursuers={n} entries, got {len(cfg['init']['pursuers'])}"
        )
    steps = g["horizon"] / g["decision_interval"]
    if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
        raise ConfigError(f"{src}: key 'game.horizon': must be a whole number of game.decision_interval")
    if math.sqrt(sum(c * c for c in g["cone_axis"])) < 1e-9:
        raise ConfigError(f"{src}: key 'game.cone_axis': must not be the zero vector")
    bad = get_rules(cfg["domain"]).config_problem(cfg)  # the domain's own checks: (key, what is wrong) or None
    if bad is not None:
        raise ConfigError(f"{src}: key '{bad[0]}': {bad[1]}")
    if cfg["obstacles"]["count"] > 0:
        olo, ohi = cfg["obstacles"]["region_lo"], cfg["obstacles"]["region_hi"]
        if any(a > b for a, b in zip(olo, ohi)):
            raise ConfigError(f"{src}: key 'obstacles.region_hi': every component must be >= obstacles.region_lo")


def set_dotted(cfg: dict, key: str, value: Any, src: str) -> None:
    """Set ``a.b.c = value`` in a nested dict, refusing keys the schema does not know and values of the wrong
    type or range; errors name ``src`` (the ``--set`` text, preset or ablation that gave the value)."""
    _check(schema_field(key, src), value, key, src)
    parts = key.split(".")
    node = cfg
    for part in parts[:-1]:
        if node.get(part) is None:
            node[part] = {}
        node = node[part]
    node[parts[-1]] = value


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` with the value parsed as YAML (numbers, lists, booleans, strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected key=value")
    key, raw = text.split("=", 1)
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as e:
        raise ConfigError(f"--set {text}: the value is not valid YAML ({getattr(e, 'problem', None) or 'parse error'})") from e
    if isinstance(value, str):  # YAML 1.1 reads 3e-4 (no dot) as a string; a number is meant
        try:
            value = float(value)
        except ValueError:
            pass
    return key.strip(), value


def task_path(task: str) -> str:
    """Path of a task by name (``orbit_3v1``) or by file path."""
    if os.path.isfile(task):
        return task
    if os.path.isdir(task):
        raise ConfigError(f"{task}: a directory, not a task file (give a task name or a YAML file)")
    if os.sep in task or task.endswith((".yaml", ".yml")):
        raise ConfigError(f"{task}: no such task file")
    path = os.path.join(TASKS_DIR, f"{task}.yaml")
    if not os.path.isfile(path):
        names = sorted(f[:-5] for f in os.listdir(TASKS_DIR) if f.endswith(".yaml"))
        raise ConfigError(f"unknown task '{task}': valid tasks are {', '.join(names)}")
    return path


def load_task(
    task: str,
    overrides: list[str] | tuple[str, ...] = (),
    preset: str | None = None,
    ablation: str | None = None,
) -> dict:
    """Load, override and validate a task; returns a plain nested dict (see ``SCHEMA``)."""
    path = task_path(task)
    return resolve(read_task_file(path), path, overrides, preset, ablation)


def read_task_file(path: str) -> dict:
    """The raw mapping of a task file; ConfigError (one line, naming the file) for anything that is not one."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise ConfigError(f"{path}: cannot be read: {e.strerror or e}") from e
    if not data.strip():
        raise ConfigError(f"{path}: empty file, not a task file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not a text file (a task file is YAML text; a checkpoint or another binary "
                          f"file?)") from e
    try:
        raw = yaml.safe_load(text)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ConfigError(f"{path}: not valid YAML{at}: {e.problem or e.context}") from e
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {' '.join(str(e).split())}") from e
    if raw is None:
        raise ConfigError(f"{path}: empty file, not a task file")
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: not a task file: expected a mapping of keys at the top level, got a "
                          f"{type(raw).__name__}")
    return raw


def _check_keys(schema: dict, data: Any, src: str, prefix: str = "") -> None:
    """Every key and value a base file sets, checked against the schema (types, ranges, choices) without asking
    for any key: a base may leave keys to the files that inherit it, but its errors name its own file."""
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: key '{prefix.rstrip('.') or '<root>'}': expected a mapping")
    for key, value in data.items():
        if schema is SCHEMA and key == "base":
            continue
        if key not in schema:
            raise _unknown_key(schema, key, src, prefix)
        if isinstance(schema[key], dict):
            if value is not None:  # an empty (null) section sets nothing
                _check_keys(schema[key], value, src, f"{prefix}{key}.")
        else:
            _check(schema[key], value, prefix + key, src)


def _merge(schema: dict, base: dict, child: dict) -> dict:
    """``child`` over ``base`` (raw mappings): sections merge key by key, ``presets`` by preset name (a preset's
    body is replaced whole), every other value replaces the base's."""
    out = dict(base)
    for key, value in child.items():
        node, old = schema.get(key), out.get(key)
        if isinstance(node, dict) and value is None:
            out.setdefault(key, None)  # an empty section changes nothing
        elif isinstance(node, dict) and isinstance(value, dict) and isinstance(old, dict):
            out[key] = _merge(node, old, value)
        elif isinstance(node, Field) and node.kind == "presets" and isinstance(value, dict) and isinstance(old, dict):
            out[key] = {**old, **value}
        else:
            out[key] = value
    return out


def _base_path(name: str, src: str) -> tuple[str, bool]:
    """The file of ``base: name`` in ``src`` and whether ``name`` is a task name: a name (no folder, no .yaml) is
    looked up in src's folder, anything else is a path relative to it. A mapping without a file of its own
    (src is a label) looks in TASKS_DIR."""
    folder = os.path.dirname(os.path.abspath(src)) if os.path.isfile(src) else TASKS_DIR
    if "/" in name or os.sep in name or name.endswith((".yaml", ".yml")):
        return os.path.normpath(os.path.join(folder, name)), False
    return os.path.join(folder, f"{name}.yaml"), True


def merge_bases(raw: dict, src: str, _chain: tuple[str, ...] = ()) -> tuple[dict, list[str]]:
    """A raw task mapping with its ``base:`` chain merged in (``base`` removed), and the base files that gave
    values, nearest first; a mapping without ``base`` comes back as it is. ConfigError (one line, naming the
    key and the file) for a base that is not a string, cannot be found or leads back to a file of the chain;
    a bad key inside a base is named against the base file."""
    if not isinstance(raw, dict) or "base" not in raw:
        return raw, []
    name = raw["base"]
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"{src}: key 'base': expected a task name or a task file's path relative to this file "
                          f"(got {name!r})")
    chain = _chain + (os.path.realpath(src),)
    path, is_name = _base_path(name, src)
    if not os.path.isfile(path):
        where = f"no task '{name}' in {os.path.dirname(path)}" if is_name else f"no such task file {path}"
        raise ConfigError(f"{src}: key 'base': {where}")
    if os.path.realpath(path) in chain:
        loop = [os.path.basename(p) for p in chain[chain.index(os.path.realpath(path)):]] + [os.path.basename(path)]
        raise ConfigError(f"{src}: key 'base': '{name}' makes a cycle of bases ({' -> '.join(loop)})")
    base = read_task_file(path)
    _check_retired(base, path)
    _check_keys(SCHEMA, base, path)
    base, further = merge_bases(base, path, chain)
    child = {k: v for k, v in raw.items() if k != "base"}
    return copy.deepcopy(_merge(SCHEMA, base, child)), [os.path.abspath(path)] + further


TEACHER_KEYS = ("imitation_iterations", "imitation_dagger_iterations", "teacher_loss_coef")


def _teacher_off(cfg: dict, applied: list) -> list:
    """The task file's teacher (TEACHER_KEYS) turned off where a preset or an override switches to what it cannot
    serve (SAC, or simultaneous self-play) without naming a teacher key itself; a user's own teacher key keeps the
    error of ``_semantic_checks``."""
    keys = {k for k, _, _ in applied}
    switch = [w for k, v, w in applied if (k, v) in (("train.algo", "sac"), ("selfplay.mode", "simultaneous"))]
    if not switch or any(f"selfplay.{k}" in keys for k in TEACHER_KEYS):
        return []
    return [(f"selfplay.{k}", 0, f"{switch[-1]} (no teacher: it needs alternating PPO)") for k in TEACHER_KEYS
            if cfg["selfplay"][k] > 0]


def resolve(raw: dict, src: str, overrides=(), preset: str | None = None, ablation: str | None = None) -> dict:
    """Merge a raw task mapping over its bases (``base:``), validate it, then apply a preset, an ablation and
    overrides (in that order)."""
    _check_retired(raw, src)
    raw, bases = merge_bases(raw, src)
    cfg = _validate(SCHEMA, raw, src)
    applied: list[tuple[str, Any, str]] = []
    if preset is not None:
        if preset not in cfg["presets"]:
            names = ", ".join(sorted(cfg["presets"])) or "none"
            raise ConfigError(f"{src}: unknown preset '{preset}' (presets of this task: {names})")
        applied += [(k, v, f"{src} preset '{preset}'") for k, v in cfg["presets"][preset].items()]
    if ablation is not None:
        if ablation not in ABLATIONS:
            raise ConfigError(f"unknown ablation '{ablation}': valid are {', '.join(ABLATIONS)}")
        applied += [(k, v, f"ablation '{ablation}'") for k, v in ABLATIONS[ablation].items()]
    for text in overrides:
        k, v = parse_override(text)
        applied.append((k, v, f"--set {text}"))
    applied += _teacher_off(cfg, applied)
    if applied:
        raw = copy.deepcopy(raw)
        for k, v, where in applied:  # each value is checked here, so that its error names where it came from
            set_dotted(raw, k, v, where)
        cfg = _validate(SCHEMA, raw, src)
    # a rule across keys may fail because of an override: its error names the overrides too
    rule_src = src if not applied else f"{src} with {', '.join(dict.fromkeys(where for _, _, where in applied))}"
    _semantic_checks(cfg, rule_src)
    cfg["_meta"] = {"source": os.path.abspath(src) if os.path.exists(src) else src, "preset": preset, "ablation": ablation,
                    "overrides": list(overrides), "bases": bases}
    return cfg


def error_line(e: BaseException) -> str:
    """What a command-line tool prints for an input it refuses: ``error: <file>: <what is wrong>``, one line."""
    if isinstance(e, OSError) and e.filename is not None and e.strerror:
        msg = f"{e.filename}: {e.strerror}"
    else:
        msg = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
    return "error: " + (" ".join(msg.split()) or type(e).__name__)


def _sets(path: str, key: str) -> bool:
    """Whether the task file ``path`` itself sets the dotted ``key``."""
    try:
        node: Any = read_task_file(path)
    except ConfigError:
        return False
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def key_source(cfg: dict, key: str) -> str:
    """Where a resolved config's value of ``key`` came from: the last ``--set`` of it, the preset that set it,
    or the task file (the nearest of the task file and its bases that sets it)."""
    meta = cfg.get("_meta", {})
    for text in reversed(meta.get("overrides") or []):
        if text.split("=", 1)[0].strip() == key:
            return f"--set {text}"
    src = meta.get("source", cfg.get("task", "config"))
    preset = meta.get("preset")
    if preset and key in cfg.get("presets", {}).get(preset, {}):
        return f"{src} preset '{preset}'"
    if meta.get("bases") and not _sets(src, key):
        return next((b for b in meta["bases"] if _sets(b, key)), src)
    return src


def check_minibatches(cfg: dict, num_games: int) -> None:
    """ppo.num_mini_batches must divide the samples of one rollout of each side (G T evader rows, G n T pursuer
    rows); checked before anything is allocated, with the number of games the run actually uses."""
    mb = cfg["ppo"]["num_mini_batches"]
    T, n = cfg["train"]["num_steps_per_env"], cfg["game"]["num_pursuers"]
    G = int(num_games)
    if (G * T) % mb or (G * n * T) % mb:
        raise ConfigError(f"{key_source(cfg, 'ppo.num_mini_batches')}: key 'ppo.num_mini_batches': {mb} does not "
                          f"divide the samples per rollout of both sides ({G * T} evader and {G * n * T} pursuer "
                          f"samples: {G} games x {T} decisions (train.num_steps_per_env) x 1 evader and {n} "
                          f"pursuers)")


HASHED_WHEN_SET = (("rewards", "capture_charge"), ("rewards", "evader_fault_penalty"), ("selfplay", "imitation_iterations"), ("selfplay", "imitation_dagger_iterations"),
                   ("selfplay", "imitation_learning_rate"), ("selfplay", "imitation_teacher"),
                   ("selfplay", "teacher_loss_coef"), ("selfplay", "teacher_loss_iterations"), ("selfplay", "pool_slots"),
                   ("selfplay", "exploiter_iterations"), ("selfplay", "exploiter_sides"), ("selfplay", "exploiter_every"),
                   ("selfplay", "exploiter_init"))
"""Keys added to the schema after runs were made with it, hashed only where they depart from their schema
default (which leaves the training as it was): a run made before a key existed keeps its hash."""


def train_sizes(cfg: dict, device: str, num_games: int | None = None, phases: int | None = None,
                iterations: int | None = None) -> tuple[int, int, int]:
    """Games, self-play phases and PPO iterations per phase of a training run on ``device``: each one given, else
    the task file's (``train.cuda`` on a CUDA device, ``train`` otherwise)."""
    tr = cfg["train"]["cuda"] if str(device).startswith("cuda") else cfg["train"]
    return num_games or tr["num_games"], phases or tr["phases"], iterations or tr["iterations"]


STAGES = ("warmup_iterations", "imitation_iterations", "imitation_dagger_iterations", "exploiter_iterations")
"""The ``selfplay`` lengths of the stages before and between the self-play phases, which a shorter run shrinks."""


def scaled_stages(cfg: dict, fraction: float) -> list[str]:
    """``--set`` overrides that shrink the stages (``STAGES``) of ``cfg`` by ``fraction`` (< 1) of their lengths, each
    at least 1 where it was set: a run given fewer phases or iterations than its task keeps the shape of the task's
    schedule instead of spending most of its time in a warm-up of full length."""
    sp = cfg["selfplay"]
    return [f"selfplay.{k}={max(1, round(sp[k] * fraction))}" for k in STAGES if sp[k] > 0 and fraction < 1.0]


def config_hash(cfg: dict) -> str:
    """A short stable hash of everything that defines the game and the training (not ``_meta``)."""
    body = {k: (dict(v) if isinstance(v, dict) else v) for k, v in cfg.items() if not k.startswith("_")}
    domain_keys = [(name, k) for name in domains() for k, f in get_rules(name).CONFIG.items() if f.hashed_when_set]
    for sec, key in (*HASHED_WHEN_SET, *domain_keys):
        default = SCHEMA[sec][key].default
        if sec in body and body[sec].get(key, default) == default:
            body[sec].pop(key, None)
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()[:12]
