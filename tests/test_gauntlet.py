"""The held-out gauntlet: its file's rules, the evaluation against every member (mean and worst case), the CLI."""

from __future__ import annotations

import json
import os

import pytest

from pewarp import evaluate as E
from pewarp.config import ConfigError, load_task
from pewarp.exploit import side_win_rate
from pewarp.gauntlet import evaluate_gauntlet, load_gauntlet

from _helpers import train_tiny_run

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def write(tmp_path, text: str, name="g.yaml") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("task", ["orbit_2v1", "orbit_3v1", "drone_2v1"])
def test_the_project_gauntlets_load_and_hold_no_training_anchor(task):
    g = load_gauntlet(os.path.join(REPO, "tasks", "gauntlet", f"{task}.yaml"), "runs/r")
    assert g.task == task and g.of("pursuer") and g.of("evader")
    assert all(m.spec not in ("ref:idle", "ref:flee", "ref:guidance") for m in g.members)
    assert all(m.spec == os.path.join("runs/r", m.run) for m in g.members if m.run)
    cfg = load_task(task)
    from pewarp.opponents import reference_from_spec

    for m in g.members:
        if m.run is None:
            reference_from_spec(m.spec, m.side, cfg)  # every scripted member builds for its side


@pytest.mark.parametrize("body,why", [
    ("task: orbit_2v1\nmembers:\n  - {name: a, ref: 'ref:flee'}\n", "ref:flee is a training anchor"),
    ("task: orbit_2v1\nmembers:\n  - {name: a, ref: 'ref:flee*0.5', run: x}\n", "exactly one of 'ref'"),
    ("task: orbit_2v1\nmembers:\n  - {name: a, ref: 'ref:flee*0.5', colour: red}\n", "unknown key 'colour'"),
    ("task: orbit_2v1\nmembers:\n  - {name: a, run: x, sides: [referee]}\n", "'sides' must be a list"),
    ("task: orbit_2v1\nmembers:\n  - {name: a, ref: 'ref:flee(x=1)'}\n", "not KEY=VALUE of a parameter"),
    ("task: orbit_2v1\nmembers:\n  - {name: a, run: x}\n  - {name: a, run: y}\n", "the name appears twice"),
    ("task: orbit_2v1\nmembers:\n  - {name: a, run: ../x}\n", "a run's folder name"),
    ("members: []\n", "a mapping with 'task'"),
])
def test_a_bad_gauntlet_file_is_one_error_naming_the_member(tmp_path, body, why):
    with pytest.raises(ConfigError, match=why):
        load_gauntlet(write(tmp_path, body))


def test_candidates_meet_every_member_of_the_other_side_with_mean_and_worst(tmp_path, capsys):
    """Against every member: the win rates are those of single evaluations of the same games; the mean and the worst
    case follow; a candidate that is a member is refused; train/eval.py --gauntlet writes the section."""
    runs = tmp_path / "runs"
    train_tiny_run(str(runs / "member"), phases=2)
    train_tiny_run(str(runs / "cand"), phases=1)
    path = write(tmp_path, "task: orbit_2v1\nmembers:\n"
                 "  - {name: tiny, run: member, note: a tiny run}\n"
                 "  - {name: cw_half, ref: 'ref:guidance*0.5'}\n"
                 "  - {name: flee_half, ref: 'ref:flee*0.5'}\n")
    g = load_gauntlet(path, str(runs))
    assert [(m.name, m.side) for m in g.members] == [("tiny", "pursuer"), ("tiny", "evader"), ("cw_half", "pursuer"),
                                                     ("flee_half", "evader")]
    cfg = E.eval_config(load_task("orbit_2v1"))
    cand = E.load_policy(str(runs / "cand"), "pursuer", cfg, label="cand")
    guid = E.load_policy("ref:guidance", "pursuer", cfg)
    ev = E.load_policy(str(runs / "cand"), "evader", cfg, label="cand")
    res = evaluate_gauntlet(cfg, g, {"pursuer": [cand, guid], "evader": [ev]}, num_games=40)
    for side, rows in res.items():
        for r in rows:
            pol = {"cand": cand if side == "pursuer" else ev, "guidance": guid}[r["label"]]
            for m in g.of("evader" if side == "pursuer" else "pursuer"):
                opp = E.load_policy(m.spec, m.side, cfg)
                pe = (pol, opp) if side == "pursuer" else (opp, pol)
                assert r["vs"][m.name] == side_win_rate(E.evaluate(cfg, *pe, num_games=40), side)
            assert r["mean"] == pytest.approx(sum(r["vs"].values()) / len(r["vs"]))
            assert r["worst"] == min(r["vs"].values()) and r["vs"][r["worst_member"]] == r["worst"]
    itself = E.load_policy(str(runs / "member"), "pursuer", cfg)
    with pytest.raises(ConfigError, match="is the gauntlet's member 'tiny'"):
        evaluate_gauntlet(cfg, g, {"pursuer": [itself]}, num_games=4)
    from train.eval import main

    rep = tmp_path / "rep"
    assert main(["--pursuers", f"cand={runs / 'cand'}", "ref:guidance", "--evaders", f"cand={runs / 'cand'}",
                 "--gauntlet", path, "--gauntlet_runs", str(runs), "--num_games", "20", "--report", str(rep),
                 "--no_trajectory"]) == 0
    md = (rep / "report.md").read_text()
    assert "## Held-out gauntlet" in md and "| cand |" in md and "worst (member)" in md
    data = json.loads((rep / "results.json").read_text())
    assert {r["label"] for r in data["gauntlet"]["pursuer"]} == {"cand", "guidance"}
