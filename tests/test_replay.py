"""train/replay.py (animated replays of one evaluation game) and the commands train/run.py prints at its end."""

from __future__ import annotations

import os
import shlex

import numpy as np
import pytest
from PIL import Image

import train.replay as replay_cli
from pewarp import evaluate as E
from pewarp import figures as FIG
from pewarp.config import load_task

TINY = ["policy.hidden_dims=[32,32]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1",
        "ppo.num_learning_epochs=1"]


def frames_of(path: str) -> list[np.ndarray]:
    im = Image.open(path)
    out = []
    for i in range(im.n_frames):
        im.seek(i)
        out.append(np.asarray(im.convert("RGB")))
    return out


def test_replay_gif_of_an_evaluation_game(tmp_path, capsys):
    """Game N of the match-up, one frame per decision (strided), the end held; colours kept apart; the game
    replayed is the one train/eval.py plays (same cause and length)."""
    out = str(tmp_path / "r" / "orbit.gif")
    args = ["--task", "orbit_2v1", "--pursuer", "ref:guidance", "--evader", "ref:flee", "--game", "2",
            "--max_frames", "6", "--dpi", "40", "--out", out]
    assert replay_cli.main(args) == 0
    said = capsys.readouterr().out
    cfg = E.eval_config(load_task("orbit_2v1"))
    res = E.evaluate(cfg, E.load_policy("ref:guidance", "pursuer", cfg), E.load_policy("ref:flee", "evader", cfg),
                     num_games=3)
    from pewarp.game.kernels import CAUSES

    assert f"game 2 of guidance vs flee: {CAUSES[res.cause[2]]} after {res.steps[2]} decisions" in said
    frames = frames_of(out)
    assert 2 <= len(frames) <= 6
    assert frames[0].shape[0] == 5 * 40 and frames[0].shape[1] in (11 * 40, 14.5 * 40)  # with a close-up or not
    assert not np.array_equal(frames[0], frames[-1])
    im = Image.open(out)
    im.seek(im.n_frames - 1)
    assert im.info["duration"] >= 1500  # the end is held
    colours = {tuple(c) for c in frames[-1].reshape(-1, 3)}
    assert (255, 255, 255) in colours  # the background stays white
    red, blue = (214, 39, 40), (31, 119, 180)  # the evader (tab:red) and pursuer 0 (C0), unmerged
    assert red in colours and blue in colours


def test_drone_replay_has_a_close_up_of_the_small_cone(tmp_path):
    out = str(tmp_path / "drone.gif")
    args = ["--task", "drone_2v1", "--pursuer", "ref:guidance", "--evader", "ref:flee", "--game", "0",
            "--max_frames", "3", "--dpi", "30", "--out", out]
    assert replay_cli.main(args) == 0
    assert frames_of(out)[0].shape[1] == round(14.5 * 30)  # three panels: overview, close-up, distance/angle


def test_obstacle_replay_draws_the_games_spheres(tmp_path, monkeypatch):
    """The replay of an obstacle game draws that game's spheres (the ones evaluation placed at its start) once,
    on the overview."""
    drawn = []
    monkeypatch.setattr(FIG, "draw_spheres", lambda ax, spheres: drawn.append(np.array(spheres)))
    out = str(tmp_path / "obstacles.gif")
    args = ["--task", "drone_2v1_obstacles", "--pursuer", "ref:guidance", "--evader", "ref:idle", "--game", "1",
            "--max_frames", "2", "--dpi", "30", "--out", out]
    assert replay_cli.main(args) == 0
    cfg = E.eval_config(load_task("drone_2v1_obstacles"))
    res = E.evaluate(cfg, E.load_policy("ref:guidance", "pursuer", cfg), E.load_policy("ref:idle", "evader", cfg),
                     num_games=2, record=True)
    assert len(drawn) == 1 and drawn[0].shape == (cfg["obstacles"]["count"], 4)
    np.testing.assert_allclose(drawn[0], res.obstacles[1])


@pytest.mark.parametrize("args,message", [
    (["--pursuer", "runs/does_not_exist", "--evader", "ref:flee"], "runs/does_not_exist: no such file"),
    (["--task", "orbit_2v1", "--pursuer", "ref:flee", "--evader", "ref:flee"], "plays the evader, not the pursuer"),
    (["--task", "orbit_2v1", "--pursuer", "ref:nope", "--evader", "ref:flee"], "unknown reference policy 'nope'"),
    (["--task", "orbit_2v1", "--pursuer", "ref:guidance", "--evader", "ref:flee", "--game", "5", "--num_games", "3"],
     "--game 5 is not one of the --num_games 3"),
    (["--pursuer", "ref:guidance", "--evader", "ref:flee"], "give --task"),
    (["--task", "no_such_task", "--pursuer", "ref:guidance", "--evader", "ref:flee"], "no_such_task"),
])
def test_replay_bad_input_is_one_error_line(tmp_path, capsys, args, message):
    assert replay_cli.main(args + ["--out", str(tmp_path / "x.gif")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0], err
    assert not os.path.exists(tmp_path / "x.gif")


def test_replay_bad_output_name(tmp_path, capsys):
    args = ["--task", "orbit_2v1", "--pursuer", "ref:guidance", "--evader", "ref:flee", "--out", str(tmp_path / "x.png")]
    assert replay_cli.main(args) == 2
    assert "must end in .gif or .mp4" in capsys.readouterr().err


def test_run_prints_the_commands_that_evaluate_export_and_replay_it(tmp_path, capsys, monkeypatch):
    """The closing lines of train/run.py are commands that work on the run just trained (run here, each with a
    few scenarios so that the test stays short)."""
    import train.eval as eval_cli
    import train.export as export_cli
    import train.run as run_cli

    monkeypatch.chdir(tmp_path)
    args = ["--task", "orbit_2v1", "--num_games", "8", "--phases", "1", "--iterations", "1", "--log_dir", "runs",
            "--run_name", "first run"] + sum((["--set", o] for o in TINY), [])
    assert run_cli.main(args) == 0
    out = capsys.readouterr().out
    tail = out[out.index("next:"):].splitlines()[1:]
    cmds = [shlex.split(line.split("    # ")[0]) for line in tail]
    assert [c[1] for c in cmds] == ["train/eval.py", "train/eval.py", "train/export.py", "train/replay.py"]
    assert all(c[0] == "python" for c in cmds)
    tools = {"train/eval.py": eval_cli, "train/export.py": export_cli, "train/replay.py": replay_cli}
    for c in cmds:
        extra = ["--num_games", "4"] if c[1] != "train/export.py" else []
        if c[1] == "train/replay.py":
            extra += ["--max_frames", "2", "--dpi", "30"]
        assert tools[c[1]].main(c[2:] + extra) == 0, c
    assert os.path.isfile("runs/first run/replay.gif")
    assert os.path.isfile("runs/first run/eval/report.md")
    assert os.path.isfile("runs/first run/exported/pursuer/policy.json")


@pytest.mark.parametrize("tool", ["run", "eval", "export", "bench", "replay", "learn_bench", "reproduce"])
def test_every_tool_help_shows_a_worked_example(tool, capsys):
    import importlib

    mod = importlib.import_module(f"train.{tool}")
    with pytest.raises(SystemExit) as e:
        mod.parser().parse_args(["--help"]) if hasattr(mod, "parser") else mod.main(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    assert f"python train/{tool}.py --" in text
