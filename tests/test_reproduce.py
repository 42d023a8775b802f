"""train/reproduce.py at a tiny size: trains the runs one report needs and rebuilds that report."""

from __future__ import annotations

import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tiny_args(warmup_iterations: int) -> list[str]:
    """train/reproduce.py's size arguments for a tiny run: 8 games, 1 x 1 iterations, 8 evaluation games."""
    return ["--num_games", "8", "--phases", "1", "--iterations", "1", "--eval_games", "8",
            "--set", "policy.hidden_dims=[16]", "--set", "train.num_steps_per_env=4", "--set", "ppo.num_mini_batches=2",
            "--set", f"selfplay.warmup_iterations={warmup_iterations}"]


def test_one_report_from_scratch(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "docs"
    tiny = tiny_args(warmup_iterations=2)
    cmd = [sys.executable, "train/reproduce.py", "--device", "cpu", "--only", "orbit_3v1", "--runs", str(runs),
           "--out", str(out)] + tiny
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True)
    assert (runs / "orbit_3v1_full_s0" / "checkpoint.pt").is_file()
    assert not (runs / "orbit_2v1_full_s0").exists()  # only what the report needs
    walls = json.loads((runs / "wall_times.json").read_text())
    assert set(walls) == {"orbit_3v1_full_s0"} and walls["orbit_3v1_full_s0"] > 0
    report = (out / "orbit_3v1_cpu" / "report.md").read_text()
    lines = report.splitlines()
    assert lines[0] == "# Evaluation report: orbit_3v1"
    assert lines[2].startswith("Made by `python train/reproduce.py --device cpu --only orbit_3v1")
    assert "| `orbit_3v1_full_s0` | orbit_3v1 | full | 0 |" in report
    assert "Command: `python train/eval.py" in report and "guidance" in report
    res = json.loads((out / "orbit_3v1_cpu" / "results.json").read_text())
    assert res["cross_play"]["evaders"] == ["full", "flee", "idle"]
    # a second call reuses the trained run (its wall time is known) and only rebuilds the report
    r = subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True)
    assert "train/run.py" not in r.stdout
    # a run trained on another config than the one asked for now is kept aside under its hash and trained again
    from pewarp.evaluate import load_checkpoint_file

    first = load_checkpoint_file(str(runs / "orbit_3v1_full_s0"))["config_hash"]
    r = subprocess.run(cmd + ["--set", "rewards.phi=150.0"], cwd=REPO, check=True, capture_output=True, text=True)
    assert "train/run.py" in r.stdout and "was trained on config" in r.stdout
    assert [p.name for p in runs.glob("orbit_3v1_full_s0.stale-*")] == [f"orbit_3v1_full_s0.stale-{first}"]
    again = load_checkpoint_file(str(runs / "orbit_3v1_full_s0"))
    assert again["config_hash"] != first and again["cfg"]["rewards"]["phi"] == 150.0
    # so is a run of the same config trained for other sizes (the hash covers the config, not --iterations)
    more = [a if a != "1" or cmd[i - 1] != "--iterations" else "2" for i, a in enumerate(cmd)]
    assert more != cmd
    r = subprocess.run(more + ["--set", "rewards.phi=150.0"], cwd=REPO, check=True, capture_output=True, text=True)
    assert "train/run.py" in r.stdout and "was trained on config" in r.stdout
    second = again["config_hash"]
    assert (runs / f"orbit_3v1_full_s0.stale-{second}-8x1x1").is_dir()
    assert load_checkpoint_file(str(runs / "orbit_3v1_full_s0"))["plan"]["iterations"] == 2
    # a run whose wall time was never recorded (stopped part-way, another reproduce.py's, or trained by hand) stops
    # the tool with one line before anything trains, and is left where it is
    (runs / "wall_times.json").unlink()
    r = subprocess.run(more + ["--set", "rewards.phi=150.0"], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 1 and "train/run.py" not in r.stdout and "Traceback" not in r.stderr
    assert "orbit_3v1_full_s0 holds a run with no wall time" in r.stderr.strip().splitlines()[-1]
    assert load_checkpoint_file(str(runs / "orbit_3v1_full_s0"))["plan"]["iterations"] == 2


def test_parallel_training_of_a_report_with_two_runs(tmp_path):
    runs, out = tmp_path / "runs", tmp_path / "docs"
    tiny = tiny_args(warmup_iterations=1)
    cmd = [sys.executable, "train/reproduce.py", "--device", "cpu", "--only", "drone_2v1_obstacles", "--runs", str(runs),
           "--out", str(out), "--parallel", "2"] + tiny
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, text=True)
    walls = json.loads((runs / "wall_times.json").read_text())
    assert set(walls) == {"drone_2v1_full_s0", "drone_2v1_obstacles_full_s0"}
    for name in walls:  # each run's own output went to its log, and it ended with a checkpoint
        assert (runs / name / "checkpoint.pt").is_file() and (runs / f"{name}.log").stat().st_size > 0
    report = (out / "drone_2v1_obstacles_cpu" / "report.md").read_text()
    assert "Up to 2 training runs shared the device at once" in report
    assert "| `drone_2v1_obstacles_full_s0` | drone_2v1_obstacles | full | 0 |" in report


def test_unknown_report_is_one_clear_error():
    r = subprocess.run([sys.executable, "train/reproduce.py", "--device", "cpu", "--only", "orbit_9v1"], cwd=REPO,
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "orbit_9v1" in r.stderr


def test_three_method_reports_train_ours_ppo_and_sac():
    """The methods reports (Tables 6-8) ask for the full method, plain PPO (the baseline ablation) and SAC on the
    baseline's settings, and name them ours / ppo / sac on both sides of the cross-play table."""
    from train import reproduce as R

    plan = R.reports("RUNS")
    for task in ("orbit_2v1", "drone_2v1"):
        rep = plan[f"methods_{task}"]
        assert rep["needs"] == [f"{task}_full_s0", f"{task}_baseline_s0", f"{task}_sac_s0"]
        assert [R.RUNS[n] for n in rep["needs"]] == [(task, "full", 0, "ppo"), (task, "baseline", 0, "ppo"),
                                                    (task, "baseline", 0, "sac")]
        a = rep["args"]
        pursuers, evaders = a[a.index("--pursuers") + 1:a.index("--evaders")], a[a.index("--evaders") + 1:]
        want = [f"ours={os.path.join('RUNS', f'{task}_full_s0')}", f"ppo={os.path.join('RUNS', f'{task}_baseline_s0')}",
                f"sac={os.path.join('RUNS', f'{task}_sac_s0')}"]
        assert pursuers == want + ["ref:guidance"]
        assert evaders[:5] == want + ["ref:flee", "ref:idle"] and "--perturbation" in evaders
    # the SAC run is trained with --algo sac, the others with PPO
    assert R.RUNS["orbit_2v1_sac_s0"][3] == "sac" and R.RUNS["orbit_2v1_full_s0"][3] == "ppo"
    # the ablation report still takes only the PPO runs
    assert not any("sac" in n for n in plan["orbit_2v1"]["needs"])


def test_gauntlet_reports_train_the_runs_their_files_name():
    """A gauntlet report trains the evaluated seed-0 run and every learned member its file names, each a run of
    the table (so ``train/reproduce.py --only gauntlet_TASK`` builds it from nothing), and evaluates against it."""
    from pewarp.gauntlet import load_gauntlet
    from train import reproduce as R

    plan = R.reports("RUNS")
    for task in ("orbit_2v1", "orbit_3v1", "drone_2v1"):
        rep = plan[f"gauntlet_{task}"]
        path = os.path.join("tasks", "gauntlet", f"{task}.yaml")
        learned = load_gauntlet(os.path.join(REPO, path)).runs()
        assert learned and rep["needs"] == [f"{task}_full_s0"] + learned
        assert all(R.RUNS[n][0] == task for n in rep["needs"])
        a = rep["args"]
        assert a[a.index("--gauntlet") + 1] == path and a[a.index("--gauntlet_runs") + 1] == "RUNS"
        assert a[a.index("--pursuers") + 1] == f"full={os.path.join('RUNS', f'{task}_full_s0')}"
