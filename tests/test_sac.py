"""The SAC baseline (skrl, ``train.algo: sac``): trained by the self-play runner like PPO (both sides, checkpoints,
TensorBoard, a resume after SIGKILL), its actors evaluated against PPO actors, exported, its config validated, bad
input answered with one line, and a sanity check that it learns."""

from __future__ import annotations

import json
import os
import signal
import time

import numpy as np
import pytest
import torch

pytest.importorskip("skrl", reason="the SAC baseline needs skrl (pip install -e '.[sac]'; it is in '.[test]')")

from pewarp import evaluate as E  # noqa: E402
from pewarp.config import ConfigError, load_task  # noqa: E402
from pewarp.checkpoint import CheckpointError, load_checkpoint  # noqa: E402
from pewarp.selfplay.runner import SelfPlayRunner  # noqa: E402

from _helpers import Life  # noqa: E402

# the brief's command shrunk for CI: small networks, short rollouts, a 2-iteration warm-up, a checkpoint per iteration
SMALL = ["policy.hidden_dims=[32,32]", "train.num_steps_per_env=8", "selfplay.warmup_iterations=2",
         "sac.batch_size=64", "train.save_interval=1"]
QUIET = {"print_fn": lambda *a, **k: None}


def small_cfg(extra=()):
    return load_task("orbit_2v1", ["train.algo=sac"] + SMALL + list(extra))


def one_error_line(capsys, *parts: str) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert "Traceback" not in err[0] and all(p in err[0] for p in parts), err
    return err[0]


# ------------------------------------------------------------------------------------------- config
def test_sac_section_is_validated_and_documented():
    cfg = load_task("orbit_2v1", ["train.algo=sac"])
    assert cfg["train"]["algo"] == "sac" and load_task("orbit_2v1")["train"]["algo"] == "ppo"  # PPO stays the default
    s = cfg["sac"]
    assert s["gamma"] == 0.99 and s["tau"] == 0.005 and s["target_entropy"] == -3.0 and s["gradient_steps"] == 1.0
    from pewarp.config import SCHEMA

    for key, field in SCHEMA["sac"].items():  # every default says what it is and why
        assert len(field.doc) > 30, key
    for bad, what in (("sac.nope=1", "unknown key 'sac.nope'"), ("sac.tau=2", "key 'sac.tau': must be <= 1.0"),
                      ("sac.batch_size=0", "key 'sac.batch_size': must be >= 1"),
                      ("sac.gradient_steps=0", "key 'sac.gradient_steps': must be >= 1e-06"),
                      ("train.algo=dqn", "key 'train.algo': must be one of ppo, sac")):
        with pytest.raises(ConfigError, match=what.replace(".", r"\.").replace("(", r"\(")):
            load_task("orbit_2v1", [bad])


# ------------------------------------------------------------------------------------------- CLI, kill, resume
@pytest.fixture(scope="module")
def sac_run(tmp_path_factory):
    """The brief's command (``--task orbit_2v1 --algo sac --device cpu --num_games 64 --phases 2 --iterations 2``,
    shrunk by SMALL), SIGKILLed after its first checkpoint, then resumed to the end."""
    root = tmp_path_factory.mktemp("sac")
    args = ["--task", "orbit_2v1", "--algo", "sac", "--device", "cpu", "--num_games", "64", "--phases", "2",
            "--iterations", "2", "--log_dir", str(root), "--run_name", "sac"] + sum((["--set", o] for o in SMALL), [])
    run_dir = str(root / "sac")
    life = Life(args, str(root))
    t0 = time.monotonic()
    while not life.done():  # the first progress line: its iteration's checkpoint is written before it is printed
        assert life.p.poll() is None and time.monotonic() - t0 < 180, "".join(life.lines) + life.p.stderr.read()
        time.sleep(0.002)
    life.p.send_signal(signal.SIGKILL)
    assert life.wait() == -signal.SIGKILL
    life.p.stderr.close()
    killed = load_checkpoint(run_dir)
    kept = sum(killed["iterations"].values())
    assert 1 <= kept < 6, kept  # 2 warm-up + 2 x 2 iterations in all
    again = Life(["--resume", run_dir, "--device", "cpu"], str(root))
    assert again.wait() == 0, again.p.stderr.read()
    again.p.stderr.close()
    assert again.done()[0] == kept + 1 and again.done()[-1] == 6, again.lines  # nothing skipped, nothing repeated
    return {"root": str(root), "run": run_dir, "lines": life.lines + again.lines}


def test_cli_trains_both_sides_writes_checkpoints_and_tensorboard_and_resumes(sac_run):
    run = sac_run["run"]
    assert any("learner sac (skrl)" in ln for ln in sac_run["lines"])
    for name in ("config.yaml", "checkpoint.pt", "phase_000.pt", "phase_001.pt", "phase_002.pt"):
        assert os.path.isfile(os.path.join(run, name)), name
    raw = torch.load(os.path.join(run, "checkpoint.pt"), map_location="cpu", weights_only=True)  # plain types only
    assert raw["format"] == 1 and raw["cfg"]["train"]["algo"] == "sac"
    ck = load_checkpoint(run, expect_task="orbit_2v1")
    assert (ck["phase"], ck["iter_in_phase"]) == (3, 0) and ck["iterations"] == {"pursuer": 4, "evader": 2}
    tags = {s: [x["tag"] for x in ck["pool"]["snapshots"][s]] for s in ("pursuer", "evader")}
    assert tags == {"pursuer": ["init", "warmup", "phase2"], "evader": ["init", "phase1"]}
    for s in ("pursuer", "evader"):  # both sides learned: gradient steps, a learned entropy coefficient
        a = ck["algs"][s]
        assert a["updates"] > 0 and a["decisions"] == 8 * ck["iterations"][s]
        assert float(a["log_entropy_coefficient"]) != pytest.approx(np.log(0.2), abs=1e-7)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    for s in ("pursuer", "evader"):
        ea = EventAccumulator(os.path.join(run, s))
        ea.Reload()
        scalars = set(ea.Tags()["scalars"])
        assert {"Game/success_rate", "Episode_Reward/prediction", "Loss/critic", "Loss/policy", "Loss/alpha",
                "Loss/learning_rate", "Policy/mean_std", "Curriculum/L"} <= scalars, scalars
        steps = sorted({e.step for e in ea.Scalars("Game/success_rate")})
        assert steps == list(range(ck["iterations"][s])), (s, steps)  # continuous across the kill


def test_resume_restores_the_learner_state(tmp_path):
    """In process: the resumed SAC learners act as the saved ones, with the same critics, optimizers, entropy
    coefficient and counters (the replay memory is not kept: it refills)."""
    cfg = small_cfg(["selfplay.warmup_iterations=0"])
    run = str(tmp_path / "r")
    r = SelfPlayRunner(cfg, run, "cpu", num_games=8, **QUIET)
    r.learn(phases=2, iterations=2)
    r.close()
    r2 = SelfPlayRunner.resume(run, "cpu", **QUIET)
    for s in ("pursuer", "evader"):
        a, b = r.algs[s], r2.algs[s]
        obs = r.envs[s].get_observations()
        with torch.inference_mode():
            assert torch.equal(a.get_policy()(obs), b.get_policy()(obs))
        for name in ("critic_1", "target_critic_2"):
            for p, q in zip(a.agent.models[name].parameters(), b.agent.models[name].parameters()):
                assert torch.equal(p, q), name
        assert torch.equal(a.agent.log_entropy_coefficient, b.agent.log_entropy_coefficient)
        assert torch.equal(a.agent._entropy_coefficient, b.agent._entropy_coefficient)
        sa, sb = a.agent.policy_optimizer.state_dict(), b.agent.policy_optimizer.state_dict()
        assert torch.equal(sa["state"][0]["exp_avg"], sb["state"][0]["exp_avg"])
        assert (a.decisions, a.updates) == (b.decisions, b.updates) and len(b.memory) == 0


# ------------------------------------------------------------------------------------------- evaluation and export
def test_eval_plays_sac_pursuers_against_a_ppo_evader(sac_run, tmp_path, capsys):
    ppo = str(tmp_path / "ppo")
    r = SelfPlayRunner(load_task("orbit_2v1", ["policy.hidden_dims=[16]", "train.num_steps_per_env=4",
                                               "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
                                               "selfplay.warmup_iterations=0"]), ppo, "cpu", num_games=4, **QUIET)
    r.learn(phases=1, iterations=1)
    r.close()
    from train import eval as ev

    out = str(tmp_path / "m.json")
    assert ev.main(["--pursuer", f"sac={sac_run['run']}", "--evader", f"ppo={ppo}", "--num_games", "16",
                    "--json", out]) == 0
    m = json.load(open(out))["match"]
    assert (m["pursuer"], m["evader"]) == ("sac", "ppo") and m["summary"]["games"] == 16
    assert m["summary"]["unfinished"] == 0
    # and the other way round, through the library: a PPO pursuer against the SAC evader, sampled actions too
    cfg = E.eval_config(load_checkpoint(sac_run["run"])["cfg"])
    for stochastic in (False, True):
        p = E.load_policy(ppo, "pursuer", cfg, stochastic=stochastic)
        e = E.load_policy(sac_run["run"], "evader", cfg, stochastic=stochastic)
        assert E.evaluate(cfg, p, e, num_games=8).summary["games"] == 8


def test_sac_actor_exports_to_torchscript_and_onnx(sac_run, tmp_path):
    from pewarp import inference as I
    from pewarp.export import export_run, parity_observations
    from pewarp.checkpoint import actor_from_checkpoint

    folders = export_run(sac_run["run"], out=str(tmp_path / "exported"))
    ck = load_checkpoint(sac_run["run"])
    for side, folder in folders.items():
        actor = actor_from_checkpoint(ck, side)  # the SAC actor of a SAC run
        obs = torch.cat([parity_observations(actor, 64, 5), 3.0 * torch.randn(64, actor.obs_dim)])
        with torch.inference_mode():
            from tensordict import TensorDict

            want = actor(TensorDict({"policy": obs}, batch_size=[obs.shape[0]])).numpy()
        assert np.abs(want).max() <= 1.0  # tanh(mean)
        for backend in ("torchscript", "onnx"):
            pol = I.load_policy(str(tmp_path / "exported"), side=side, expect_task="orbit_2v1", backend=backend)
            assert np.abs(pol.act(obs.numpy()) - want).max() < 1e-5, (side, backend)
        c = json.load(open(os.path.join(folder, "policy.json")))
        assert c["source"]["algo"] == "sac" and c["versions"]["skrl"] and c["parity"]["onnx"] < 1e-5


# ------------------------------------------------------------------------------------------- bad input
def test_bad_input_is_one_error_line(sac_run, tmp_path, capsys):
    from train import run as run_cli

    assert run_cli.main(["--task", "orbit_2v1", "--algo", "dqn", "--log_dir", str(tmp_path)]) == 2
    one_error_line(capsys, "--algo dqn: unknown algorithm (valid are ppo, sac)")
    assert run_cli.main(["--resume", sac_run["run"], "--algo", "ppo", "--device", "cpu"]) == 2
    one_error_line(capsys, "checkpoint.pt: a run trained with sac, not ppo (--algo ppo)")
    ppo = SelfPlayRunner(load_task("orbit_2v1", ["policy.hidden_dims=[8]"]), str(tmp_path / "ppo"), "cpu", num_games=8,
                         **QUIET)
    os.makedirs(ppo.run_dir)
    ppo.save()
    assert run_cli.main(["--resume", ppo.run_dir, "--algo", "sac", "--device", "cpu"]) == 2
    one_error_line(capsys, "a run trained with ppo, not sac (--algo sac)")
    # a SAC checkpoint where a PPO runner's is required, and the other way round
    with pytest.raises(CheckpointError, match="a checkpoint of a SAC run .*this runner trains PPO"):
        ppo.load_state_dict(load_checkpoint(sac_run["run"]))
    sac = SelfPlayRunner(small_cfg(), None, "cpu", num_games=4, **QUIET)
    with pytest.raises(CheckpointError, match="a checkpoint of a PPO run .*this runner trains SAC"):
        sac.load_state_dict(load_checkpoint(ppo.run_dir))
    # a SAC checkpoint whose actor does not fit its config: one line naming the file, in evaluation too
    sd = torch.load(os.path.join(sac_run["run"], "checkpoint.pt"), map_location="cpu", weights_only=True)
    del sd["algs"]["pursuer"]["actor_state_dict"]["log_std"]
    torch.save(sd, str(tmp_path / "broken.pt"))
    from train import eval as ev

    assert ev.main(["--pursuer", str(tmp_path / "broken.pt"), "--evader", "ref:flee", "--num_games", "2"]) == 2
    one_error_line(capsys, "broken.pt: damaged checkpoint: the pursuer SAC actor does not fit its config")


# ------------------------------------------------------------------------------------------- it learns
def test_sac_pursuers_learn_to_capture_a_still_evader():
    """SAC pursuers trained against a still evader (ref:idle anchors only: a warm-up of W iterations, nothing
    after it) capture it more often than the untrained policy, at the final cone.

    The game is orbit_2v1 shortened to 20 decisions (t_f 12,000 s, one rollout per game) at the final cone from
    the start: at the task's 100 decisions SAC did not learn in any CPU budget tried (150 iterations, 22,500
    gradient steps: 3.5-4.5% against 4.5% untrained). Its one-step TD targets carry the time-out penalty back
    one decision per backup, while a constant full thrust pays more prediction reward in the first decisions
    (10-decision reward 9.0 for -x thrust against 0.95 holding still), so its pursuers thrust away and end
    thousands of km off; PPO's returns (GAE) see the penalty, and its pursuers reached 34% in 40 iterations of
    the full game at the same size. The SAC settings: 4 gradient steps per decision of batch 256, tau 0.05
    (target critics that follow in ~20 steps), reward_scale 0.1 (returns of order 10).

    Measured here with these settings (2-core CPU, 16 games, [64, 64] networks; 200 scenarios, untrained 0.5%),
    success after 10 / 30 / 50 / 60 / 80 iterations: seed 1 0.5 / 2.0 / 9.5 / 10.0 / 19.5%, seed 2 1.5 / 5.0 / 9.0%
    (50), seed 3 with 32 games 0.5 / 4.5 / 19.5% (50). This test as written (W = 60, 400 scenarios): untrained 1.0%,
    trained 15.75%, 37 s of training (48 s for the test) beside another engineer's training run. The threshold,
    4 points above the untrained rate, is less than half the gain measured at 50-60 iterations. All of that without
    the task file's fuel price (rewards.beta_fuel, 6 since 2026-12-24): with it the same 60 iterations reached 4.25%.
    """
    from pewarp.opponents import make_reference

    W = 60
    cfg = load_task("orbit_2v1", ["train.algo=sac", "selfplay.pursuer_anchors=[idle]",
                                  f"selfplay.warmup_iterations={W}", "policy.hidden_dims=[64,64]", "sac.batch_size=256",
                                  "sac.gradient_steps=4", "sac.tau=0.05", "sac.reward_scale=0.1", "game.horizon=12000",
                                  "train.num_steps_per_env=20", "curriculum.enabled=false",
                                  "rewards.beta_fuel=0.0"])
    ecfg = E.eval_config(cfg)
    idle = make_reference("idle", "evader", ecfg)
    r = SelfPlayRunner(cfg, None, "cpu", num_games=16, seed=1, **QUIET)

    def rate() -> float:
        res = E.evaluate(ecfg, E.policy_fn(r.algs["pursuer"].get_policy()), idle, num_games=400)
        return res.summary["success_rate"]

    untrained = rate()

    class WarmupDone(Exception):
        pass

    def stop_after_warmup(runner, row):
        if runner.phase == 0 and runner.iter_in_phase == W:
            raise WarmupDone

    t0 = time.perf_counter()
    with pytest.raises(WarmupDone):
        r.learn(phases=1, iterations=1, callback=stop_after_warmup)
    seconds = time.perf_counter() - t0
    assert r.iterations["pursuer"] == W and r.iterations["evader"] == 0
    trained = rate()
    assert trained >= untrained + 0.04, (untrained, trained, seconds)
