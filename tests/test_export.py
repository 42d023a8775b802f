"""Policy export: TorchScript/ONNX parity with the in-process actor, the inference helper's
observations against the engine's, and the contract checks (wrong task, side, layout, files)."""

from __future__ import annotations

import json
import os
import shutil
import sys

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from pewarp import export as E
from pewarp import inference as I
from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.rl.vecenv import SIDES, observation_view

from _helpers import play_random

TINY = ["policy.hidden_dims=[32,32]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1",
        "ppo.num_learning_epochs=1"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """A tiny trained run of orbit_2v1 (16 games, one phase of one iteration), exported."""
    from pewarp.selfplay.runner import SelfPlayRunner

    run_dir = str(tmp_path_factory.mktemp("run") / "r")
    cfg = load_task("orbit_2v1", TINY)
    runner = SelfPlayRunner(cfg, run_dir, "cpu", num_games=16, print_fn=lambda *a, **k: None)
    runner.write_config()
    runner.learn(phases=1, iterations=1)
    runner.close()
    folders = E.export_run(run_dir)
    return runner, run_dir, folders


def random_obs(actor, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    around = E.parity_observations(actor, 128, seed)
    raw = torch.randn(128, actor.obs_dim, generator=gen)
    return torch.cat([around, raw])


def play(game: Game, steps: int, seed: int = 1) -> None:
    """Step the games with random actions (some end and restart)."""
    play_random(game, steps, seed)


def engine_states(game: Game) -> dict:
    t = game.t
    cur = t.curriculum.numpy()
    return {"pos": t.pos.numpy().copy(), "vel": t.vel.numpy().copy(), "ref_pos": t.ref_pos.numpy().copy(),
            "step": t.step_count.numpy().copy(), "L": float(cur[0]), "theta": float(cur[1]),
            "obstacles": t.obstacles.numpy().copy()}


# ---------------------------------------------------------------------------------------------------- parity
@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("backend", ["torchscript", "onnx"])
def test_exported_policy_matches_in_process(run, side, backend):
    runner, run_dir, folders = run
    actor = runner.algs[side].get_policy()
    actor.eval()
    pol = I.load_policy(os.path.join(run_dir, "exported"), side=side, expect_task="orbit_2v1", backend=backend)
    game_obs = observation_view(runner.game, side)["policy"].clone()
    for obs in (random_obs(actor, 3), game_obs):
        with torch.inference_mode():
            ref = actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]])).numpy()
        got = pol.act(obs.numpy())
        assert got.shape == ref.shape == (obs.shape[0], 3)
        assert np.abs(got - ref).max() < 1e-5
    c = pol.contract
    assert c["parity"][backend] < 1e-5 and c["config_hash"] == E.config_hash(runner.cfg)
    assert c["decision_interval"] == {"value": 600.0, "unit": "s"}
    assert c["action"]["unit"] == "m/s" and c["action"]["u_max"] == 2.0
    assert set(c["versions"]) >= {"pewarp", "torch", "rsl-rl-lib", "warp"}


def test_control_scaling(run):
    _, run_dir, _ = run
    pol = I.load_policy(os.path.join(run_dir, "exported"), side="evader", backend=None)
    u = pol.control(np.array([[0.1, 0.0, 0.0], [3.0, 4.0, 0.0], [np.nan, 0.0, 0.0]]))
    np.testing.assert_allclose(u, [[0.2, 0.0, 0.0], [1.2, 1.6, 0.0], [0.0, 0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(pol.control([[3.0, 4.0, 0.0]], kernel_units=True), [[1.2e-3, 1.6e-3, 0.0]])


# ---------------------------------------------------------------------------------------------------- observations
@pytest.mark.parametrize("side", SIDES)
def test_helper_observation_matches_engine_run(run, side):
    """The exported contract rebuilds the engine's observations of the trained run's games."""
    runner, run_dir, _ = run
    game = runner.game
    play(game, 7)
    s = engine_states(game)
    assert len(set(s["step"].tolist())) >= 1
    pol = I.load_policy(os.path.join(run_dir, "exported"), side=side, backend=None)
    want = observation_view(game, side)["policy"].numpy()
    got = pol.observation(s["pos"], s["vel"], ref_pos=s["ref_pos"], step=s["step"], L=s["L"], theta=s["theta"])
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    # one game, unbatched states
    one = pol.observation(s["pos"][3], s["vel"][3], ref_pos=s["ref_pos"][3], step=int(s["step"][3]), L=s["L"],
                          theta=s["theta"])
    rows = slice(3 * game.num_pursuers, 4 * game.num_pursuers) if side == "pursuer" else slice(3, 4)
    np.testing.assert_allclose(one, want[rows], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("task", ["orbit_3v1", "drone_2v1", "drone_2v1_obstacles"])
def test_helper_observation_matches_engine_tasks(task):
    """Other layouts: three pursuers (cyclic order), the drone's cone axis and arena, obstacles."""
    cfg = load_task(task)
    game = Game(cfg, 16, "cpu", seed=5)
    play(game, 25 if cfg["domain"] == "drone" else 5, seed=2)
    if cfg["domain"] == "drone":  # half the evaders slower than axis_min_speed: the fixed-axis fallback
        n = game.num_pursuers
        slow = torch.randn(game.num_games // 2, 3, generator=torch.Generator().manual_seed(4))
        game.t.vel[::2, n] = 0.3 * slow / slow.norm(dim=1, keepdim=True)
        game.t.actions.zero_()
        game.step()
    s = engine_states(game)
    for side in SIDES:
        contract = E.make_contract(cfg, side, game.obs_dim)
        I.check_layout(contract)
        got = I.build_observation(contract, s["pos"], s["vel"], s["ref_pos"], s["step"], s["L"], s["theta"],
                                  obstacles=s["obstacles"] if cfg["obstacles"]["count"] else None)
        want = observation_view(game, side)["policy"].numpy()
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5, err_msg=f"{task} {side}")


# ---------------------------------------------------------------------------------------------------- contract
def copy_side(run_dir: str, side: str, dst) -> str:
    folder = str(dst / side)
    shutil.copytree(os.path.join(run_dir, "exported", side), folder)
    return folder


def edit_contract(folder: str, fn) -> None:
    path = os.path.join(folder, "policy.json")
    with open(path) as f:
        c = json.load(f)
    fn(c)
    with open(path, "w") as f:
        json.dump(c, f)


def test_wrong_task_or_side_fails(run):
    _, run_dir, _ = run
    exp = os.path.join(run_dir, "exported")
    with pytest.raises(I.PolicyContractError, match="task 'orbit_2v1', expected task 'orbit_3v1'"):
        I.load_policy(exp, side="pursuer", expect_task="orbit_3v1")
    with pytest.raises(I.PolicyContractError, match="not the evader"):
        I.load_policy(os.path.join(exp, "pursuer"), side="evader")
    with pytest.raises(I.PolicyContractError, match="pass side="):
        I.load_policy(exp)
    with pytest.raises(I.PolicyContractError, match="config hash"):
        I.load_policy(exp, side="pursuer", expect_config_hash="000000000000")


def _rename(c):
    c["observation"]["columns"][19]["name"] = "cone_length"


def _drop(c):
    c["observation"]["columns"].pop()
    c["observation"]["dim"] -= 1


def _scale(c):
    c["game"]["pos_scale"] = 50.0


def _version(c):
    c["observation"]["layout_version"] = 0


@pytest.mark.parametrize("change,message", [
    (_rename, "layout changed at column 19: name 'cone_length' in the export, 'cone_L' here"),
    (_drop, "layout changed: the export has 23 inputs"),
    (_scale, "layout changed at column 0 \\(self_rel_pos_x\\): scale 100.0 in the export, 50.0"),
    (_version, "layout version 0"),
])
def test_changed_layout_fails(run, tmp_path, change, message):
    _, run_dir, _ = run
    folder = copy_side(run_dir, "pursuer", tmp_path)
    I.load_policy(folder, expect_task="orbit_2v1", backend="onnx")  # the copy itself is fine
    edit_contract(folder, change)
    with pytest.raises(I.PolicyContractError, match=message):
        I.load_policy(folder, expect_task="orbit_2v1")


def test_replaced_model_file_fails(run, tmp_path):
    _, run_dir, _ = run
    folder = copy_side(run_dir, "evader", tmp_path)
    shutil.copy(os.path.join(run_dir, "exported", "pursuer", "policy.onnx"), os.path.join(folder, "policy.onnx"))
    # same architecture, other weights: the pursuer and evader files differ after training the pursuer
    with pytest.raises(I.PolicyContractError, match="sha256 differs"):
        I.load_policy(folder, backend="onnx")


@pytest.mark.parametrize("missing", ["policy.pt", "policy.onnx"])
@pytest.mark.parametrize("backend", ["onnx", "torchscript", None])
def test_missing_model_file_fails(run, tmp_path, missing, backend):
    """A model file named in policy.json that is not there is an error whichever backend is asked for (its
    sha256 used to be skipped then), and so is a contract entry pointing outside the export folder."""
    _, run_dir, _ = run
    folder = copy_side(run_dir, "pursuer", tmp_path)
    I.load_policy(folder, backend=backend)  # complete: fine
    os.remove(os.path.join(folder, missing))
    with pytest.raises(I.PolicyContractError, match=f"{missing}: the .* file named in policy.json is missing"):
        I.load_policy(folder, backend=backend)


def test_contract_file_entries_are_checked(run, tmp_path):
    _, run_dir, _ = run
    folder = copy_side(run_dir, "pursuer", tmp_path)
    edit_contract(folder, lambda c: c["files"]["onnx"].update(path="../evader/policy.onnx"))
    with pytest.raises(I.PolicyContractError, match="must be a file name in the export folder"):
        I.load_policy(folder, backend=None)
    edit_contract(folder, lambda c: c.pop("files"))
    with pytest.raises(I.PolicyContractError, match="lists no model files"):
        I.load_policy(folder, backend=None)


def test_checkpoint_layout_mismatch_fails(run):
    runner, _, _ = run
    with pytest.raises(E.ExportError, match="layout changed since training"):
        E.make_contract(runner.cfg, "pursuer", obs_dim=runner.game.obs_dim + 1)


def test_cli(run, tmp_path, capsys):
    _, run_dir, _ = run
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "train"))
    import export as cli  # train/export.py

    assert cli.main(["--run", str(tmp_path / "missing")]) == 2
    assert "missing: no such run directory" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["--run", run_dir, "--side", "referee"])
    assert "invalid choice: 'referee'" in capsys.readouterr().err
    assert cli.main(["--run", run_dir, "--checkpoint", "nope.pt"]) == 2
    assert "nope.pt: no checkpoint there" in capsys.readouterr().err
    out = tmp_path / "ex"
    assert cli.main(["--run", run_dir, "--side", "evader", "--out", str(out)]) == 0
    assert sorted(os.listdir(out)) == ["evader"]
    assert sorted(os.listdir(out / "evader")) == ["policy.json", "policy.onnx", "policy.pt"]
    I.load_policy(str(out), side="evader", expect_task="orbit_2v1", backend="torchscript")
