"""Loading a task: its file found by name or path, read safely, merged over its bases, overridden (presets,
ablations, ``--set``) and validated; and the one-line error a command prints."""

from __future__ import annotations

import copy
import os
from typing import Any

import yaml

from pewarp.config.schema import ABLATIONS, SCHEMA, TEACHER_KEYS, ConfigError
from pewarp.config.validate import (_check, _check_retired, _semantic_checks, _unknown_key, _validate, parse_override,
                                    set_dotted)
from pewarp.fields import Field


def _tasks_dir() -> str:
    """Where the task files are: ``pewarp/_tasks`` inside an installed wheel (``pip install .`` copies the
    top-level ``tasks/`` there as package data, see pyproject.toml), else the ``tasks/`` folder of the
    source checkout this package was imported from (also an editable install)."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the pewarp package
    packaged = os.path.join(here, "_tasks")
    if os.path.isdir(packaged):
        return packaged
    return os.path.join(os.path.dirname(here), "tasks")


TASKS_DIR = _tasks_dir()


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


def _teacher_off(cfg: dict, applied: list) -> list:
    """The task file's teacher (TEACHER_KEYS) turned off where a preset or an override switches to what it cannot
    serve (SAC, or simultaneous self-play) without naming a teacher key itself, and its residual actor
    (``policy.residual_scale``, an RSL-RL PPO model) where the switch is to SAC without naming that key; a user's own
    teacher or residual key keeps the error of ``_semantic_checks``."""
    keys = {k for k, _, _ in applied}
    switch = [w for k, v, w in applied if (k, v) in (("train.algo", "sac"), ("selfplay.mode", "simultaneous"))]
    off = []
    if switch and not any(f"selfplay.{k}" in keys for k in TEACHER_KEYS):
        off += [(f"selfplay.{k}", 0, f"{switch[-1]} (no teacher: it needs alternating PPO)") for k in TEACHER_KEYS
                if cfg["selfplay"][k] > 0]
    sac = [w for k, v, w in applied if (k, v) == ("train.algo", "sac")]
    if sac and "policy.residual_scale" not in keys and cfg["policy"]["residual_scale"] > 0:
        off.append(("policy.residual_scale", 0.0, f"{sac[-1]} (no residual actor: it is an RSL-RL PPO model)"))
    return off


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
