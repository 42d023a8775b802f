"""Task files that inherit another's values (``base:``): the merge, chains, the errors, and the two task files
that inherit (orbit_3v1 from orbit_2v1, drone_2v1_obstacles from drone_2v1)."""

from __future__ import annotations

import os

import pytest
import yaml

from pewarp import config as C
from pewarp.config import ConfigError, config_hash, load_task

TASKS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tasks")


def flat(cfg: dict, prefix: str = "") -> dict:
    """dotted key -> value of a resolved config (``_meta`` left out; a preset's body is one value)."""
    out = {}
    for k, v in cfg.items():
        if k.startswith("_"):
            continue
        if isinstance(v, dict) and k != "presets":
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[prefix + k] = v
    return out


def write(path, data) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return str(path)


def raw_task(name: str) -> dict:
    with open(os.path.join(TASKS, f"{name}.yaml")) as f:
        return yaml.safe_load(f)


@pytest.fixture
def base_file(tmp_path):
    """A complete task file (orbit_2v1's values) at tmp_path/base.yaml."""
    raw = raw_task("orbit_2v1")
    raw["task"] = "base"
    return write(tmp_path / "base.yaml", raw)


# ------------------------------------------------------------------------------------- the merge
def test_a_child_overrides_a_scalar_a_section_key_and_a_list(tmp_path, base_file):
    child = write(tmp_path / "child.yaml", {
        "base": "base", "task": "child", "seed": 3,                     # scalars
        "game": {"pursuer_u_max": 1.5},                                 # one key of a section
        "policy": {"hidden_dims": [32]},                                # a list is a value: replaced, not merged
        "train": {"cuda": {"phases": 2}},                               # a key of a subsection
        "selfplay": {"pursuer_anchors": ["flee"]},
    })
    base, cfg = load_task(base_file), load_task(child)
    assert (cfg["task"], cfg["seed"], cfg["game"]["pursuer_u_max"]) == ("child", 3, 1.5)
    assert cfg["policy"]["hidden_dims"] == [32] and cfg["selfplay"]["pursuer_anchors"] == ["flee"]
    assert cfg["train"]["cuda"] == {**base["train"]["cuda"], "phases": 2}
    changed = {k for k, v in flat(cfg).items() if flat(base)[k] != v}
    assert changed == {"task", "seed", "game.pursuer_u_max", "policy.hidden_dims", "train.cuda.phases",
                       "selfplay.pursuer_anchors"}
    assert "base" not in cfg and cfg["_meta"]["bases"] == [os.path.abspath(base_file)]
    assert cfg["_meta"]["source"] == os.path.abspath(child)


def test_presets_merge_by_name_and_a_preset_body_is_replaced_whole(tmp_path, base_file):
    child = write(tmp_path / "child.yaml", {"base": "base", "task": "child", "presets": {
        "paper": {"curriculum.tp": [1.0, 2.0]}, "short": {"train.phases": 2}}})
    base, cfg = load_task(base_file), load_task(child)
    assert cfg["presets"]["paper"] == {"curriculum.tp": [1.0, 2.0]}  # not merged with the base's paper preset
    assert cfg["presets"]["short"] == {"train.phases": 2}
    assert len(base["presets"]["paper"]) > 1
    assert load_task(child, preset="paper")["ppo"] == base["ppo"]  # the base's preset entries are gone
    assert load_task(child, preset="short")["train"]["phases"] == 2


def test_an_empty_section_in_a_child_changes_nothing(tmp_path, base_file):
    child = write(tmp_path / "child.yaml", "base: base\ntask: child\ngame:\nppo:\n")
    base, cfg = load_task(base_file), load_task(child)
    assert cfg["game"] == base["game"] and cfg["ppo"] == base["ppo"]


def test_a_child_resolves_as_the_flat_file_of_its_merged_values(tmp_path, base_file):
    """Inheriting is only a way of writing a task file: the resolved config and its hash are the flat file's."""
    child = write(tmp_path / "child.yaml", {"base": "base", "task": "child", "game": {"num_pursuers": 3}})
    merged, bases = C.merge_bases(C.read_task_file(child), child)
    assert "base" not in merged and bases == [os.path.abspath(base_file)]
    flat_file = write(tmp_path / "flat" / "child.yaml", merged)
    a, b = load_task(child), load_task(flat_file)
    assert {k: v for k, v in a.items() if k != "_meta"} == {k: v for k, v in b.items() if k != "_meta"}
    assert config_hash(a) == config_hash(b) and b["_meta"]["bases"] == []
    for ablation in C.ABLATIONS:  # presets, ablations and overrides apply on top of the merged values
        ov = ["train.num_games=64"]
        assert config_hash(load_task(child, ov, "paper", ablation)) == config_hash(load_task(flat_file, ov, "paper", ablation))


def test_a_chain_of_two_bases_and_a_path_relative_to_the_child(tmp_path, base_file):
    mid = write(tmp_path / "common" / "mid.yaml", {"base": "../base.yaml", "game": {"num_pursuers": 3},
                                                   "seed": 5, "ppo": {"gamma": 0.9}})
    child = write(tmp_path / "runs" / "child.yaml", {"base": "../common/mid.yaml", "task": "child", "seed": 6})
    cfg = load_task(child)
    assert (cfg["game"]["num_pursuers"], cfg["seed"], cfg["ppo"]["gamma"]) == (3, 6, 0.9)  # nearest file wins
    assert cfg["ppo"]["learning_rate"] == load_task(base_file)["ppo"]["learning_rate"]      # from the far base
    assert cfg["_meta"]["bases"] == [os.path.abspath(mid), os.path.abspath(base_file)]     # nearest first


def test_a_task_name_is_looked_up_in_the_child_files_folder(tmp_path):
    child = write(tmp_path / "child.yaml", {"base": "orbit_2v1", "task": "child"})
    with pytest.raises(ConfigError, match=r"child.yaml: key 'base': no task 'orbit_2v1' in "):
        load_task(child)
    # a mapping with no file of its own (a label as its source) names a task of TASKS_DIR
    cfg = C.resolve({"base": "orbit_2v1", "task": "x"}, "label")
    assert cfg["game"] == load_task("orbit_2v1")["game"] and cfg["_meta"]["source"] == "label"


# ------------------------------------------------------------------------------------- errors
def one_line_error(path: str, match: str) -> str:
    with pytest.raises(ConfigError, match=match) as e:
        load_task(path)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_a_cycle_of_bases_is_one_error_naming_the_key_and_the_file(tmp_path):
    a = write(tmp_path / "a.yaml", "base: b\ntask: a\n")
    b = write(tmp_path / "b.yaml", "base: a.yaml\ntask: b\n")
    msg = one_line_error(a, r"key 'base': 'a.yaml' makes a cycle of bases \(a.yaml -> b.yaml -> a.yaml\)")
    assert msg.startswith(b)  # the file whose base closes the loop
    me = write(tmp_path / "me.yaml", "base: me\ntask: me\n")
    assert one_line_error(me, r"cycle of bases \(me.yaml -> me.yaml\)").startswith(f"{me}: key 'base'")


def test_a_missing_base_or_one_that_is_not_a_string_is_one_error_naming_the_key_and_the_file(tmp_path):
    child = write(tmp_path / "child.yaml", "base: nope\ntask: child\n")
    one_line_error(child, rf"^{tmp_path}/child.yaml: key 'base': no task 'nope' in {tmp_path}$")
    write(tmp_path / "child.yaml", "base: sub/nope.yaml\ntask: child\n")
    one_line_error(child, rf"^{child}: key 'base': no such task file {tmp_path}/sub/nope.yaml$")
    (tmp_path / "folder.yaml").mkdir()
    write(tmp_path / "child.yaml", "base: folder.yaml\ntask: child\n")
    one_line_error(child, rf"^{child}: key 'base': no such task file")
    for bad in ("5", "[orbit_2v1]", "{a: 1}", "null", "''", "true"):
        write(tmp_path / "child.yaml", f"base: {bad}\ntask: child\n")
        one_line_error(child, rf"^{child}: key 'base': expected a task name or a task file's path")


def test_a_bad_key_in_a_base_is_named_against_the_base_file(tmp_path, base_file):
    child = write(tmp_path / "child.yaml", {"base": "base", "task": "child", "game": {"num_pursuers": 3}})
    raw = raw_task("orbit_2v1")
    cases = [
        (("game", "nope"), 1, r"unknown key 'game.nope' \(valid keys here: "),
        (("nope",), 1, r"unknown key 'nope' \(valid keys here: base, curriculum, "),
        (("game", "num_pursuers"), "three", r"key 'game.num_pursuers': expected a number"),  # even where the child overrides it
        (("ppo", "gamma"), 2.0, r"key 'ppo.gamma': must be <= 1.0"),
        (("game",), 5, r"key 'game': expected a mapping"),
        (("presets", "paper"), {"curriculum.tpp": 1}, r"unknown key 'curriculum.tpp' in 'presets.paper'"),
        (("rewards", "keepin_win"), True, r"key 'rewards.keepin_win' was retired"),
    ]
    for keys, value, match in cases:
        bad = yaml.safe_load(yaml.safe_dump(raw))
        node = bad
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
        write(tmp_path / "base.yaml", bad)
        msg = one_line_error(child, match)
        assert msg.startswith(f"{base_file}: "), msg
    # the same bad key in the child is named against the child
    write(tmp_path / "base.yaml", raw)
    write(tmp_path / "child.yaml", {"base": "base", "task": "child", "game": {"nope": 1}})
    assert one_line_error(child, r"unknown key 'game.nope'").startswith(f"{child}: ")
    # a base that is not a task file at all
    write(tmp_path / "base.yaml", "- a\n- b\n")
    assert one_line_error(child, r"not a task file").startswith(f"{base_file}: ")


def test_a_key_missing_from_the_whole_chain_is_named_against_the_child(tmp_path):
    write(tmp_path / "partial.yaml", "game:\n  num_pursuers: 3\n")  # a base need not be a task by itself
    child = write(tmp_path / "child.yaml", "base: partial\ntask: child\n")
    one_line_error(child, rf"^{child}: missing required key 'domain'$")


def test_base_is_not_a_config_key():
    with pytest.raises(ConfigError, match=r"--set base=orbit_2v1: unknown key 'base'"):
        load_task("orbit_3v1", ["base=orbit_2v1"])


def test_a_value_error_names_the_file_of_the_chain_that_set_the_value():
    """check_minibatches names where ppo.num_mini_batches came from: the child if it sets it, else its base."""
    with pytest.raises(ConfigError, match=r"drone_2v1.yaml: key 'ppo.num_mini_batches': 16 does not divide"):
        C.check_minibatches(load_task("drone_2v1_obstacles"), 5)
    with pytest.raises(ConfigError, match=r"orbit_3v1.yaml: key 'ppo.num_mini_batches': 16 does not divide"):
        C.check_minibatches(load_task("orbit_3v1", ["train.num_steps_per_env=3"]), 5)


# ------------------------------------------------------------------------------------- the task files
def test_orbit_3v1_is_orbit_2v1_with_a_third_pursuer():
    two, three = load_task("orbit_2v1"), load_task("orbit_3v1")
    assert three["game"]["num_pursuers"] == 3 and three["task"] == "orbit_3v1"
    assert three["description"] == "3 pursuers vs 1 evader near GEO (paper Section 4.5)"
    diff = {k for k, v in flat(three).items() if flat(two)[k] != v}
    # 4 CPU phases (the main job's time) and its own fuel price (a still evader cost 3 pursuers more than CW at 6),
    # not capped (three pursuers hold the GPU attack without the cap that orbit_2v1 needs), 4 epochs (the main job's time)
    assert diff == {"task", "description", "game.num_pursuers", "train.phases", "rewards.beta_fuel", "rewards.fuel_cap",
                    "ppo.num_learning_epochs"}
    assert three["train"]["phases"] == 4 and two["train"]["phases"] == 8
    assert three["rewards"]["beta_fuel"] == 12.0 and two["rewards"]["beta_fuel"] == 6.0
    assert three["rewards"]["fuel_cap"] == 0.0 and two["rewards"]["fuel_cap"] == 30.0
    assert three["ppo"]["num_learning_epochs"] == 4 and two["ppo"]["num_learning_epochs"] == 5
    assert three["_meta"]["bases"] == [os.path.join(os.path.dirname(three["_meta"]["source"]), "orbit_2v1.yaml")]
    # hand-checked values of the flat file this one replaced
    assert three["ppo"]["num_mini_batches"] == 16 and three["ppo"]["learning_rate"] == 1e-3
    assert three["train"]["cuda"] == {"num_games": 16384, "phases": 8, "iterations": 15}
    assert three["selfplay"]["pursuer_anchors"] == ["idle", "flee", "flee"] and three["presets"] == two["presets"]
    assert three["init"]["pursuers"] == [[0.0, 0.0, 0.0]]  # one offset for every pursuer


def test_drone_2v1_obstacles_is_drone_2v1_with_obstacles_and_what_it_sets():
    plain, obst = load_task("drone_2v1"), load_task("drone_2v1_obstacles")
    child = C.read_task_file(os.path.join(TASKS, "drone_2v1_obstacles.yaml"))
    assert child["base"] == "drone_2v1"
    set_here = set(flat({k: v for k, v in child.items() if k != "base"}))
    # every value the file does not set is drone_2v1's
    assert all(flat(plain)[k] == v for k, v in flat(obst).items() if k not in set_here)
    # hand-checked values of the flat file this one replaced
    assert obst["obstacles"] == {"count": 6, "radius": [4.0, 8.0], "region_lo": [10.0, -10.0, 2.0],
                                 "region_hi": [90.0, 60.0, 30.0], "clearance": 3.0, "c": 0.2, "scale": 3.0}
    assert (obst["rewards"]["crash_penalty"], obst["rewards"]["terminal_error_max"]) == (0.0, 12.0)
    assert (obst["curriculum"]["until"], obst["curriculum"]["obstacle_radius"]) == (0.2, [1.0, 1.0])
    assert (obst["train"]["phases"], obst["train"]["iterations"]) == (8, 20)
    assert obst["train"]["cuda"] == {"num_games": 16384, "phases": 8, "iterations": 20}
    sp = obst["selfplay"]
    assert (sp["warmup_iterations"], sp["imitation_iterations"], sp["imitation_teacher"], sp["teacher_loss_coef"]) == \
        (40, 40, "guidance(mates=true)", 3.0)
    assert (obst["ppo"]["learning_rate"], obst["policy"]["init_std"], obst["policy"]["residual_scale"]) == (1e-4, 0.1, 0.5)
    assert plain["policy"]["residual_scale"] == 0.5  # drone_2v1's pursuers are residual too (each file says why)
    assert obst["description"].startswith("2 pursuer drones vs 1 evader drone among 6 spherical obstacles")
    # unchanged from drone_2v1, as the flat file had them
    assert obst["drone"]["evader_speed_max"] == 7.0 and obst["rewards"]["psi"] == 5.0
    assert obst["selfplay"]["pursuer_anchors"] == ["idle", "idle", "flee"] and obst["eval"]["num_games"] == 500


def test_every_task_file_that_inherits_names_a_task_of_tasks_and_sets_its_own_name():
    for name in sorted(f[:-5] for f in os.listdir(TASKS) if f.endswith(".yaml")):
        raw = C.read_task_file(os.path.join(TASKS, f"{name}.yaml"))
        assert raw.get("task") == name  # a child never inherits its base's task name
        if "base" in raw:
            assert os.path.isfile(os.path.join(TASKS, f"{raw['base']}.yaml")), name
        assert "base" not in load_task(name)
