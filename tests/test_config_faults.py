"""Task-file loader faults: a seeded fuzz of every key of every task file, the source an error names
(task file, preset, --set), the CUDA sizes every task states, and checks made before anything is allocated."""

from __future__ import annotations

import copy
import glob
import math
import os
import random

import pytest
import yaml

from pewarp import config as C
from pewarp.config import ConfigError, load_task, resolve

TASKS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tasks")
TASK_FILES = sorted(glob.glob(os.path.join(TASKS, "*.yaml")))


def raw_of(path: str) -> dict:
    """A task file's mapping with its ``base:`` chain merged in: every value the task has, as a flat file."""
    return C.merge_bases(C.read_task_file(path), path)[0]


def key_paths(raw: dict, prefix: tuple = ()) -> list[tuple]:
    """Every key of a task mapping, sections and values; a preset's entries are one level (dotted keys)."""
    out = []
    for k, v in raw.items():
        p = prefix + (k,)
        out.append(p)
        if isinstance(v, dict) and p != ("presets",) and not (len(p) == 2 and p[0] == "presets"):
            out += key_paths(v, p)
        elif isinstance(v, dict) and p == ("presets",):
            for name, body in v.items():
                out.append(p + (name,))
                out += [p + (name, dotted) for dotted in body]
    return out


def field_of(path: tuple):
    """The schema field (or section dict) of a key path."""
    if path[0] == "presets" and len(path) == 3:
        return C.schema_field(path[2], "test")
    if path[0] == "presets" and len(path) == 2:
        return {}  # one preset: a mapping
    node = C.SCHEMA
    for part in path:
        node = node[part]
    return node


def get_parent(raw: dict, path: tuple) -> dict:
    node = raw
    for part in path[:-1]:
        node = node[part]
    return node


def bad_types(field) -> list:
    """Values of the wrong type for a field (or a section): always errors."""
    if isinstance(field, dict):
        return [5, "text", [1, 2], True]
    k = field.kind
    if k in ("int", "float"):
        return ["text", [1.0], {"a": 1}, None, True]
    if k == "bool":
        return ["yes", 1, None, [True]]
    if k == "str":
        return [5, 2.5, ["a"], None, {"a": "b"}]
    if k in ("vec3", "pair", "range2"):
        return ["text", 5, {"a": 1}, None, ["a", "b", "c"][: 3 if k == "vec3" else 2]]
    if k == "vec3s":
        return ["text", 5, [], [[1.0, 2.0]], [["x", 0.0, 0.0]]]
    if k == "ints":
        return ["text", 5, [], [1.5], ["a"]]
    if k == "presets":
        return ["text", [1], {"p": 5}, {"p": {"nope.key": 1}}, {"p": {"game": 1}}]
    if k in ("names", "laws"):
        return ["idle", 5, [5], {"a": "idle"}, None]
    raise AssertionError(k)


def out_of_range(field, value) -> list:
    """Values of the right type outside the field's range or choices: always errors."""
    if isinstance(field, dict) or field.kind in ("bool", "presets"):
        return []
    k = field.kind
    lo, hi = field.lo, field.hi
    scalars = [math.nan, math.inf, -math.inf]
    if lo is not None:
        scalars.append(lo - (abs(lo) + 1.0) if k != "int" else int(lo) - 1)
    if hi is not None:
        scalars.append(hi * 10 + 1 if k != "int" else int(hi) * 10 + 1)
    if k == "int":
        return [v for v in scalars if not isinstance(v, float) or not math.isfinite(v)] + [2.5]
    if k == "float":
        return scalars
    if k == "str":
        return ["no-such-choice"] if field.choices else []
    if k == "vec3":
        return [[1.0, 2.0], [1.0, 2.0, 3.0, 4.0]] + [[s, 0.0, 0.0] for s in scalars[:2]]
    if k in ("pair", "range2"):
        out = [[1.0], [1.0, 2.0, 3.0]] + [[s, s] for s in scalars]
        if k == "range2" and value[0] < value[1]:
            out.append([value[1], value[0]])  # min > max
        return out
    if k == "vec3s":
        return [[[1.0, 2.0, math.nan]], [[1.0, 2.0]]]
    if k == "ints":
        return [[0], [1, 10**9]] if lo is not None else [[2.5]]
    if k == "names":
        return [["no-such-anchor"], ["idle", "no-such-anchor"]]
    if k == "laws":  # an unknown law, a parameter the law lacks, a bad multiplier, a malformed spec
        return [["no-such-anchor"], ["idle", "flee(no_such_key=1)"], ["idle*0"], ["flee(gain="]]
    raise AssertionError(k)


def expect_config_error(raw: dict, src: str, names: list[str], allow_success: bool) -> None:
    """resolve(raw) either succeeds (where allowed) or raises one ConfigError, one line, naming a key of ``names``."""
    try:
        resolve(raw, src)
    except ConfigError as e:
        msg = str(e)
        assert "\n" not in msg, msg
        assert msg.startswith(src), msg
        assert any(n in msg for n in names), f"{names} not named in: {msg}"
    else:
        assert allow_success, f"{names}: a bad value was accepted"


@pytest.mark.parametrize("path", TASK_FILES, ids=os.path.basename)
def test_fuzz_every_key_gives_one_config_error_naming_it(path):
    rng = random.Random(f"pewarp-fuzz-{os.path.basename(path)}")
    base = raw_of(path)
    resolve(copy.deepcopy(base), path)  # the file itself is valid
    paths = key_paths(base)
    assert len(paths) > 60
    tried = 0
    for kp in paths:
        field = field_of(kp)
        name = ".".join(kp)
        # deletion: an error naming the key unless the schema has a default for it
        raw = copy.deepcopy(base)
        del get_parent(raw, kp)[kp[-1]]
        required = not isinstance(field, dict) and field.default is None and kp[0] != "presets"
        expect_config_error(raw, path, [name], allow_success=not required)
        # a wrong type and an out-of-range value: always an error naming the key
        value = get_parent(base, kp)[kp[-1]]
        for bad in rng.sample(bad_types(field), 2) + rng.sample(out_of_range(field, value),
                                                               min(2, len(out_of_range(field, value)))):
            raw = copy.deepcopy(base)
            get_parent(raw, kp)[kp[-1]] = bad
            expect_config_error(raw, path, [name], allow_success=False)
            tried += 1
    # several keys at once: the error names one of them
    for _ in range(150):
        raw = copy.deepcopy(base)
        picked = rng.sample([p for p in paths if len(p) > 1 and p[0] != "presets"], 3)
        names = []
        for kp in picked:
            parent = get_parent(raw, kp)
            if not isinstance(parent, dict) or kp[-1] not in parent:
                continue  # inside a section an earlier pick replaced
            field = field_of(kp)
            choices = bad_types(field) + out_of_range(field, parent[kp[-1]])
            parent[kp[-1]] = rng.choice(choices)
            names.append(".".join(kp))
        expect_config_error(raw, path, names, allow_success=False)
    assert tried > 200


@pytest.mark.parametrize("path", TASK_FILES, ids=os.path.basename)
def test_fuzz_damaged_text_gives_a_config_error_naming_the_file(path, tmp_path):
    """Truncations, deleted lines and flipped bytes of a task file: it loads, or one ConfigError line naming it."""
    rng = random.Random(f"pewarp-text-{os.path.basename(path)}")
    data = open(path, "rb").read()
    lines = data.split(b"\n")
    target = str(tmp_path / "task.yaml")
    for k in range(60):
        kind = k % 3
        if kind == 0:
            bad = data[: rng.randrange(len(data))]
        elif kind == 1:
            drop = set(rng.sample(range(len(lines)), rng.randint(1, 6)))
            bad = b"\n".join(ln for i, ln in enumerate(lines) if i not in drop)
        else:
            b = bytearray(data)
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            bad = bytes(b)
        with open(target, "wb") as f:
            f.write(bad)
        try:
            load_task(target)
        except ConfigError as e:
            assert "\n" not in str(e) and str(e).startswith(target), str(e)


@pytest.mark.parametrize("content,message", [
    (b"", "empty file"),
    (b"   \n# only a comment\n", "empty file"),
    (b"PK\x03\x04\x00\xff\xfe binary", "not a text file"),
    (b"- a\n- b\n", "expected a mapping of keys at the top level, got a list"),
    (b"task: x\n  domain: [\n", "not valid YAML at line"),
])
def test_task_files_that_are_not_task_files(tmp_path, content, message):
    path = tmp_path / "t.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message) as e:
        load_task(str(path))
    assert str(e.value).startswith(str(path)) and "\n" not in str(e.value)
    with pytest.raises(ConfigError, match="a directory, not a task file"):
        load_task(str(tmp_path))
    with pytest.raises(ConfigError, match="no such task file"):
        load_task(str(tmp_path / "nope.yaml"))


# ------------------------------------------------------------------------------------- sources
@pytest.mark.parametrize("override,message", [
    ("game.pursuer_u_max=-1", r"^--set game.pursuer_u_max=-1: key 'game.pursuer_u_max': must be >="),
    ("ppo.num_mini_batches=many", r"^--set ppo.num_mini_batches=many: key 'ppo.num_mini_batches': expected a number"),
    ("curriculum.L=[1.0]", r"^--set curriculum.L=\[1.0\]: key 'curriculum.L': expected a list of 2 numbers"),
    ("game.nope=1", r"^--set game.nope=1: unknown key 'game.nope'"),
    ("game=1", r"^--set game=1: key 'game' is a section"),
    ("policy.hidden_dims=[32,", r"^--set policy.hidden_dims=\[32,: the value is not valid YAML"),
    ("game.horizon=100.0", r"orbit_2v1.yaml with --set game.horizon=100.0: key 'game.horizon': must be a whole number"),
])
def test_a_bad_override_is_reported_against_the_set_text(override, message):
    with pytest.raises(ConfigError, match=message):
        load_task("orbit_2v1", [override])


def test_the_failure_charge_needs_a_discount_to_compound_at():
    with pytest.raises(ConfigError, match=r"key 'rewards.failure_charge': compounds at 1 / ppo.gamma, which must be > 0"):
        load_task("orbit_2v1", ["rewards.failure_charge=true", "ppo.gamma=0"])
    assert load_task("orbit_2v1", ["ppo.gamma=0"])["ppo"]["gamma"] == 0.0  # without the charge a zero discount is valid


def test_a_bad_preset_is_reported_against_the_preset(tmp_path):
    raw = raw_of(os.path.join(TASKS, "orbit_2v1.yaml"))
    raw["presets"]["paper"]["curriculum.tp"] = [5.0]
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"t.yaml: key 'presets.paper.curriculum.tp': expected a list of 2"):
        load_task(str(path))  # found when the file is read, not only when the preset is used
    raw["presets"]["paper"] = {"curriculum.tpp": [5.0, 10.0]}
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"t.yaml: unknown key 'curriculum.tpp' in 'presets.paper'"):
        load_task(str(path))


# ------------------------------------------------------------------------------------- CUDA sizes
def test_every_task_states_its_cuda_sizes(tmp_path):
    for path in TASK_FILES:
        cuda = raw_of(path)["train"]["cuda"]
        assert {"num_games", "phases", "iterations"} <= set(cuda), path
        assert load_task(path)["train"]["cuda"]["num_games"] == cuda["num_games"]
    raw = raw_of(os.path.join(TASKS, "drone_2v1.yaml"))
    del raw["train"]["cuda"]
    path = tmp_path / "no_cuda.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"no_cuda.yaml: missing required key 'train.cuda.num_games'"):
        load_task(str(path))


@pytest.mark.parametrize("task,sizes", [("drone_2v1", (16384, 8, 20)), ("drone_2v1_obstacles", (16384, 8, 20)),
                                        ("orbit_3v1", (16384, 8, 15))])
def test_run_on_cuda_uses_and_prints_the_task_sizes(monkeypatch, capsys, tmp_path, task, sizes):
    """train/run.py on a CUDA device takes the task's train.cuda sizes and prints them (device faked: the
    runner is replaced by a recorder, nothing is allocated)."""
    import pewarp.engine
    import pewarp.selfplay.runner as R
    from train.run import main

    seen = {}

    class Recorder:
        def __init__(self, cfg, run_dir, device, num_games, seed):
            seen.update(num_games=num_games, device=device)
            self.run_dir = run_dir

        def write_config(self):
            pass

        def learn(self, phases, iterations):
            seen.update(phases=phases, iterations=iterations)

        def close(self):
            pass

    monkeypatch.setattr(pewarp.engine, "resolve_device", lambda d: "cuda:0")
    monkeypatch.setattr(R, "SelfPlayRunner", Recorder)
    assert main(["--task", task, "--log_dir", str(tmp_path), "--run_name", "r"]) == 0
    G, P, K = sizes
    assert (seen["num_games"], seen["phases"], seen["iterations"], seen["device"]) == (G, P, K, "cuda:0")
    out = capsys.readouterr().out
    assert f"{G} games on cuda:0," in out and f"then {P} phases x {K} iterations" in out


# ------------------------------------------------------------------------------------- before allocation
def test_num_mini_batches_is_checked_before_anything_is_allocated(monkeypatch):
    import pewarp.selfplay.runner as R

    def no_game(*a, **k):
        raise AssertionError("the game was allocated before the configuration was checked")

    monkeypatch.setattr(R, "Game", no_game)
    cfg = load_task("orbit_2v1", ["ppo.num_mini_batches=3", "train.num_steps_per_env=4"])
    with pytest.raises(ConfigError, match=r"^--set ppo.num_mini_batches=3: key 'ppo.num_mini_batches': 3 does not "
                                          r"divide .* \(16 evader and 32 pursuer samples: 4 games"):
        R.SelfPlayRunner(cfg, None, "cpu", num_games=4, print_fn=lambda *a, **k: None)
    cfg = load_task("orbit_2v1", ["train.num_steps_per_env=3"])  # 16 mini-batches, from the task file
    with pytest.raises(ConfigError, match=r"orbit_2v1.yaml: key 'ppo.num_mini_batches': 16 does not divide"):
        R.SelfPlayRunner(cfg, None, "cpu", num_games=5, print_fn=lambda *a, **k: None)


def test_the_fuel_match_needs_the_price_beyond_the_evader():
    with pytest.raises(ConfigError, match=r"key 'rewards.fuel_match': says what rewards.fuel_beyond_evader spares"):
        load_task("orbit_2v1", ["rewards.fuel_match=game", "rewards.fuel_beyond_evader=false"])
