"""Validation of a task config against the schema: each value's type and range, the checks across keys, stored
configs brought up to date, dotted overrides, and the derived sizes and hash."""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

import yaml

from pewarp.config.schema import ConfigError, HASHED_WHEN_SET, RETIRED, SCHEMA, STAGES
from pewarp.dynamics import domains, get_rules
from pewarp.fields import Field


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
    from pewarp.game.spec import learner_section

    learner = learner_section(cfg)
    if cfg["rewards"]["fuel_match"] != "decision" and not cfg["rewards"]["fuel_beyond_evader"]:
        raise ConfigError(f"{src}: key 'rewards.fuel_match': says what rewards.fuel_beyond_evader spares, which is off")
    if cfg["rewards"]["failure_charge"] and cfg[learner]["gamma"] <= 0:
        raise ConfigError(f"{src}: key 'rewards.failure_charge': compounds at 1 / {learner}.gamma, which must be > 0")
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
    residual = cfg["policy"]["residual_scale"] > 0
    if residual and cfg["train"]["algo"] != "ppo":
        raise ConfigError(f"{src}: key 'policy.residual_scale': the residual actor is an RSL-RL PPO model; "
                          f"train.algo is {cfg['train']['algo']}")
    if imitation and (sp["mode"] != "alternating" or cfg["train"]["algo"] != "ppo"):
        raise ConfigError(f"{src}: key '{uses_teacher[0]}': the imitation teacher's stage and loss need "
                          f"selfplay.mode: alternating and train.algo: ppo")
    if imitation or residual:
        try:  # the teacher's maker says whether it can fly this domain's pursuers (CW needs orbital motion, ...)
            make_reference(name, "pursuer", cfg, **reference_spec("ref:" + sp["imitation_teacher"])[1])
        except (TypeError, ValueError) as e:  # TypeError: a keyword the domain's law does not take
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
    if g["safety_filter"] and get_rules(cfg["domain"]).IMPULSIVE:
        raise ConfigError(f"{src}: key 'game.safety_filter': the filter limits an acceleration command; the "
                          f"{cfg['domain']} domain's control is an impulse")
    bad = get_rules(cfg["domain"]).config_problem(cfg)  # the domain's own checks: (key, what is wrong) or None
    if bad is not None:
        raise ConfigError(f"{src}: key '{bad[0]}': {bad[1]}")
    r = cfg["rewards"]
    if r["separation_c"] > 0 and r["separation_range"] <= g["d_safe_pp"]:
        raise ConfigError(f"{src}: key 'rewards.separation_range': must exceed game.d_safe_pp = {g['d_safe_pp']} "
                          f"when rewards.separation_c > 0 (got {r['separation_range']})")
    if r["clearance_c"] > 0 and r["clearance_range"] <= 0:
        raise ConfigError(f"{src}: key 'rewards.clearance_range': must be > 0 when rewards.clearance_c > 0")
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


def train_sizes(cfg: dict, device: str, num_games: int | None = None, phases: int | None = None,
                iterations: int | None = None) -> tuple[int, int, int]:
    """Games, self-play phases and PPO iterations per phase of a training run on ``device``: each one given, else
    the task file's (``train.cuda`` on a CUDA device, ``train`` otherwise)."""
    tr = cfg["train"]["cuda"] if str(device).startswith("cuda") else cfg["train"]
    return num_games or tr["num_games"], phases or tr["phases"], iterations or tr["iterations"]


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
