"""The learning benchmark on a tiny CPU budget: variants trained, snapshots evaluated, table and figure."""

from __future__ import annotations

import json
import os
import sys

import pytest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "train"))

import learn_bench as LB  # noqa: E402

from pewarp.bench.learning import headline  # noqa: E402

TINY = ["policy.hidden_dims=[16]", "train.num_steps_per_env=4", "ppo.num_mini_batches=2",
        "ppo.num_learning_epochs=1", "train.phases=2", "train.iterations=2",
        "selfplay.warmup_iterations=0", "selfplay.anchor_prob=0.0"]


def tiny_argv(tmp_path, variants_text: str) -> tuple[list[str], object]:
    """The benchmark's arguments for a variants file of ``variants_text`` on orbit_2v1 at the TINY budget, and
    its output folder."""
    variants = tmp_path / "v.yaml"
    variants.write_text(variants_text)
    out = tmp_path / "out"
    return ["--task", "orbit_2v1", "--device", "cpu", "--num_games", "8", "--eval_games", "8", "--eval_every", "2",
            "--variants", str(variants), "--out", str(out)] + sum((["--set", s] for s in TINY), []), out


def test_two_variants_evaluated_against_fixed_opponents(tmp_path):
    argv, out = tiny_argv(tmp_path, "- name: plain\n- name: warm\n  set: [selfplay.warmup_iterations=2, "
                                    "selfplay.anchor_prob=0.5]\n")
    assert LB.main(argv) == 0
    res = json.loads((out / "results.json").read_text())
    plain, warm = res["variants"]
    assert (plain["total_iterations"], warm["total_iterations"]) == (4, 6)
    # an evaluation before training and every 2 iterations; the clock and the samples only grow
    assert [e["iteration"] for e in warm["evals"]] == [0, 2, 4, 6]
    for rec in (plain, warm):
        t = [e["train_s"] for e in rec["evals"]]
        s = [e["agent_samples"] for e in rec["evals"]]
        assert t == sorted(t) and s == sorted(s) and s[0] == 0
        for e in rec["evals"]:
            for key in ("pursuer_vs_ref:idle", "pursuer_vs_ref:flee", "pursuer_vs_own", "evader_vs_ref:guidance"):
                assert 0.0 <= e[key]["success"] <= 1.0
    # the warm-up's 2 pursuer iterations: 8 games x 4 decisions x 2 pursuers each
    assert warm["evals"][1]["agent_samples"] == 2 * 8 * 4 * 2
    # CW guidance against an untrained evader: the scripted law captures it
    assert plain["evals"][0]["evader_vs_ref:guidance"]["success"] >= 0.75
    table = (out / "table.md").read_text()
    assert "| plain |" in table and "| warm |" in table
    assert (out / "learning.png").stat().st_size > 10_000
    # one variant alone (as parallel runs do), then the table rebuilt from the variant files
    assert LB.main(argv + ["--only", "warm"]) == 0
    (out / "table.md").unlink()
    assert LB.main(argv + ["--collect"]) == 0
    assert "| warm |" in (out / "table.md").read_text() and "| plain |" in (out / "table.md").read_text()


def test_headline_is_the_first_evaluation_past_each_target():
    def ev(t, own, flee):
        return {"train_s": t, "agent_samples": 10 * t, "pursuer_vs_own": {"success": own},
                "pursuer_vs_ref:flee": {"success": flee}}

    rec = {"evals": [ev(0, 0.1, 0.2), ev(5, 0.91, 0.5), ev(9, 0.85, 0.96), ev(12, 0.95, 0.97)]}
    h = headline(rec)
    assert h["s_to_own_0.90"] == 5 and h["samples_to_own_0.90"] == 50
    assert h["s_to_ref:flee_0.95"] == 9
    assert h["final_pursuer_vs_own"] == 0.95
    assert headline({"evals": [ev(0, 0.1, 0.2)]})["s_to_own_0.90"] is None


@pytest.mark.parametrize("text, why", [("- nome: x\n", "name"), ("[]\n", "non-empty"),
                                        ("- name: a\n  sett: []\n", "unknown key 'sett'"),
                                        ("- name: a\n- name: a\n", "twice")])
def test_bad_variants_file_is_one_clear_error(tmp_path, text, why, capsys):
    p = tmp_path / "v.yaml"
    p.write_text(text)
    assert LB.main(["--task", "orbit_2v1", "--device", "cpu", "--variants", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and why in err and str(p) in err


def test_imitation_variant_is_evaluated_before_and_after_the_cloning(tmp_path):
    """A variant with an imitation stage: two evaluations at iteration 0, the second with the cloning's samples
    (3 rollouts x 8 games x 4 decisions x 2 pursuers) and time on the clock."""
    argv, out = tiny_argv(tmp_path, "- name: bc\n  set: [selfplay.imitation_iterations=3, selfplay.warmup_iterations=1]\n")
    assert LB.main(argv) == 0
    (bc,) = json.loads((out / "results.json").read_text())["variants"]
    assert [e["iteration"] for e in bc["evals"][:2]] == [0, 0]
    before, after = bc["evals"][:2]
    assert before["agent_samples"] == 0 and after["agent_samples"] == 3 * 8 * 4 * 2
    assert after["train_s"] > before["train_s"]
