"""What a new user types in the first hour, from the command line: small runs that are small, a finished run resumed,
CUDA asked for on a machine without it, an output folder that cannot be written, Warp's start-up noise."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from pewarp.config import load_task, scaled_stages

from _helpers import train_tiny_run

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["policy.hidden_dims=[8]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1"]
PROGRESS = re.compile(r"^\[phase \d+/\d+ +([\w:-]+)\] it +\d+/\d+ \((\d+)/(\d+)\)")


def run_cli(args, capsys):
    """train/run.py's main, in this process (as the command line calls it): its exit status, stdout and stderr."""
    from train.run import main

    capsys.readouterr()
    rc = main(args)
    out = capsys.readouterr()
    return rc, out.out, out.err


def sets(extra=()):
    return sum((["--set", s] for s in TINY + list(extra)), [])


def test_scaled_stages_shrink_each_stage_in_proportion_and_keep_it():
    cfg = load_task("drone_2v1_obstacles")  # imitation 40, warm-up 40
    assert scaled_stages(cfg, 0.1) == ["selfplay.warmup_iterations=4", "selfplay.imitation_iterations=4"]
    assert scaled_stages(cfg, 0.001) == ["selfplay.warmup_iterations=1", "selfplay.imitation_iterations=1"]
    assert scaled_stages(cfg, 1.0) == [] and scaled_stages(load_task("orbit_2v1", ["selfplay.warmup_iterations=0"]),
                                                           0.5) == []


def test_a_small_run_is_small_and_says_its_plan(tmp_path, capsys):
    """--phases 2 --iterations 2 of a task with a 40-iteration warm-up (120 self-play iterations): the warm-up
    shrinks with the run (to 1), the plan line says so and counts every PPO iteration, and exactly that many run; an
    explicit --set of the warm-up, or --warmup, keeps the user's value."""
    rc, out, err = run_cli(["--task", "orbit_2v1", "--phases", "2", "--iterations", "2", "--num_games", "4",
                            "--log_dir", str(tmp_path), "--run_name", "small"] + sets(), capsys)
    assert rc == 0, err
    plan = [ln for ln in out.splitlines() if ln.startswith("plan:")]
    assert plan == ["plan: warm-up of 1 iteration, then 2 phases x 2 iterations: 5 PPO iterations (stages shrunk "
                    "with the run's size: warmup_iterations=1; --warmup K sets the warm-up)"], out
    rows = [PROGRESS.match(ln) for ln in out.splitlines() if PROGRESS.match(ln)]
    assert [m.group(1) for m in rows] == ["warm-up", "evader", "evader", "pursuer", "pursuer"]
    assert rows[-1].group(2) == rows[-1].group(3) == "5"
    rc, out, err = run_cli(["--task", "orbit_2v1", "--phases", "1", "--iterations", "1", "--num_games", "4",
                            "--warmup", "3", "--log_dir", str(tmp_path), "--run_name", "w3"] + sets(), capsys)
    assert rc == 0 and "plan: warm-up of 3 iterations, then 1 phase x 1 iteration: 4 PPO iterations" in out, err
    rc, out, err = run_cli(["--task", "orbit_2v1", "--phases", "1", "--iterations", "1", "--num_games", "4",
                            "--log_dir", str(tmp_path), "--run_name", "s2"] + sets(["selfplay.warmup_iterations=2"]),
                           capsys)
    assert rc == 0 and "plan: warm-up of 2 iterations, then 1 phase x 1 iteration: 3 PPO iterations" in out, err
    # resuming the finished run says it is complete and trains nothing
    rc, out, err = run_cli(["--resume", str(tmp_path / "small")], capsys)
    assert rc == 0, err
    assert "is complete: all 3 phases of its plan" in out and not PROGRESS.search(out)


def test_cuda_on_a_machine_without_it_is_one_line_for_every_tool(tmp_path, capsys):
    """On this CPU machine (no CUDA), --device cuda with a trained run: one line, no traceback, for eval and replay."""
    import warp as wp

    from pewarp.engine import init_warp

    init_warp()
    if wp.is_cuda_available():
        pytest.skip("a CUDA device is present")
    run = str(tmp_path / "run")
    train_tiny_run(run, phases=1)
    from train import eval as ev
    from train import replay as rp

    for main, args in ((ev.main, ["--pursuer", run, "--evader", run, "--device", "cuda", "--num_games", "2"]),
                       (rp.main, ["--pursuer", run, "--evader", run, "--device", "cuda:0", "--out",
                                  str(tmp_path / "r.gif")])):
        capsys.readouterr()
        assert main(args) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert err == [f"error: device '{args[args.index('--device') + 1]}' asked for, but no CUDA device is "
                       "available (use --device cpu)"], err


def test_an_output_that_cannot_be_written_is_refused_before_the_work(tmp_path, capsys):
    """replay and an eval report where a file stands in the way of the output's folder (a read-only folder has the
    same effect for a user; root, who runs CI, may write anywhere): refused at once with one line naming the path."""
    (tmp_path / "file").write_text("x")
    blocked = tmp_path / "file"
    from train import eval as ev
    from train import replay as rp

    for main, args, path in (
            (rp.main, ["--task", "orbit_2v1", "--pursuer", "ref:guidance", "--evader", "ref:flee", "--out",
                       str(blocked / "x.gif")], str(blocked / "x.gif")),
            (ev.main, ["--task", "orbit_2v1", "--pursuer", "ref:guidance", "--evader", "ref:flee", "--report",
                       str(blocked / "rep")], str(blocked / "rep"))):
        capsys.readouterr()
        assert main(args) == 2
        err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert len(err) == 1 and err[0].startswith(f"error: {path}: cannot write there"), err


def test_ensure_writable_refuses_a_file_in_the_way(tmp_path):
    """The check the tools make before their work, where a path cannot be a folder (root can write anywhere else)."""
    from pewarp.outputs import ensure_writable

    (tmp_path / "file").write_text("x")
    with pytest.raises(OSError, match="file/out.gif: cannot write there"):
        ensure_writable(str(tmp_path / "file" / "out.gif"))
    with pytest.raises(OSError, match="cannot write there"):
        ensure_writable(str(tmp_path / "file"), folder=True)
    ensure_writable(str(tmp_path / "new" / "deep" / "out.gif"))  # a missing folder is made
    assert (tmp_path / "new" / "deep").is_dir() and not os.listdir(tmp_path / "new" / "deep")


def test_no_warp_banner_on_a_cpu_machine(tmp_path):
    """A command on this CPU machine prints no Warp start-up report and no missing-driver warning."""
    code = "from pewarp.engine import resolve_device; print(resolve_device(None))"
    p = subprocess.run([sys.executable, "-c", code], cwd=str(tmp_path), env={**os.environ, "PYTHONPATH": REPO},
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    text = p.stdout + p.stderr
    assert "Warp" not in text and "CUDA driver" not in text, text


def test_openmp_threads_sleep_unless_the_user_says_otherwise():
    """Importing pewarp sets OMP_WAIT_POLICY=PASSIVE (two spinning 2-thread jobs on 2 cores ran at 15% of one alone,
    BENCHMARKS.md) and keeps a value the user set; every tool imports pewarp before torch or Warp, as the policy
    is read when torch loads OpenMP."""
    code = "import os, pewarp, sys; sys.stdout.write(os.environ['OMP_WAIT_POLICY'])"
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    env["PYTHONPATH"] = REPO
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout == "PASSIVE", out
    out = subprocess.run([sys.executable, "-c", code], env={**env, "OMP_WAIT_POLICY": "ACTIVE"}, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0 and out.stdout == "ACTIVE", out
    first = re.compile(r"^(?:import|from) (pewarp|torch|warp)\b", re.M)
    for name in sorted(os.listdir(os.path.join(REPO, "train"))):
        if name.endswith(".py"):
            m = first.search(open(os.path.join(REPO, "train", name)).read())
            assert m is None or m.group(1) == "pewarp", f"train/{name} imports {m.group(1)} before pewarp"
