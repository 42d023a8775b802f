"""Self-play training on the CPU: phases of both sides, checkpoints, logs, curriculum, resume, contract."""

from __future__ import annotations

import glob
import math
import os

import pytest
import torch

from pewarp.config import ConfigError, load_task
from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.rl.vecenv import TeamVecEnv
from pewarp.checkpoint import load_checkpoint
from pewarp.selfplay.runner import SelfPlayRunner

TINY = [
    "policy.hidden_dims=[32,32]",
    "train.num_steps_per_env=8",
    "ppo.num_mini_batches=2",
    "ppo.num_learning_epochs=2",
    "train.save_interval=1",
    "curriculum.by=games",
    "curriculum.episodes=200",
    "selfplay.warmup_iterations=0",
    "selfplay.anchor_prob=0.0",
]


def tiny_cfg(task="orbit_2v1", extra=()):
    return load_task(task, TINY + list(extra))


def test_training_phases_write_checkpoints_logs_and_move_the_curriculum(tmp_path):
    cfg = tiny_cfg()
    run = str(tmp_path / "run")
    r = SelfPlayRunner(cfg, run, "cpu", num_games=16, print_fn=lambda *a, **k: None, check_for_nan=True)
    r.write_config()
    hist = r.learn(phases=3, iterations=2)
    r.close()
    # both sides trained, alternating, pursuers first
    assert [row["sides"][0] for row in hist] == ["pursuer"] * 2 + ["evader"] * 2 + ["pursuer"] * 2
    assert r.iterations == {"pursuer": 4, "evader": 2}
    for name in ("config.yaml", "checkpoint.pt", "phase_000.pt", "phase_001.pt", "phase_002.pt"):
        assert os.path.isfile(os.path.join(run, name)), name
    assert not glob.glob(os.path.join(run, "*.tmp*")), "temporary checkpoint files left behind"
    for side in ("pursuer", "evader"):
        assert glob.glob(os.path.join(run, side, "events.out.tfevents.*")), side
    ck = load_checkpoint(run, expect_task="orbit_2v1")
    assert ck["phase"] == 3 and ck["iter_in_phase"] == 0
    # the pool holds the initial policy plus one snapshot per finished phase of that side
    tags = {s: [x["tag"] for x in ck["pool"]["snapshots"][s]] for s in ("pursuer", "evader")}
    assert tags == {"pursuer": ["init", "phase0", "phase2"], "evader": ["init", "phase1"]}
    # curriculum: games ended across the batch move L, theta, t_p linearly from initial to final
    eps = ck["curriculum"]["episodes"]
    assert eps > 0
    prog = min(1.0, eps / 200)
    L, th, tp, f = ck["curriculum"]["values"]
    assert f == 1.0  # orbit_2v1 has no obstacles: the radius fraction stays at its default
    c = cfg["curriculum"]
    # the values were set at the start of the last step, before that step's games ended: allow one step
    assert c["L"][1] <= L <= c["L"][0]
    assert L == pytest.approx(c["L"][0] + (c["L"][1] - c["L"][0]) * prog, abs=(c["L"][0] - c["L"][1]) * 16 / 200 + 1e-3)
    assert math.degrees(th) <= c["theta"][0] and tp >= c["tp"][0]
    # TensorBoard scalars of both sides exist, continuous steps across phases
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    ea = EventAccumulator(os.path.join(run, "pursuer"))
    ea.Reload()
    steps = [e.step for e in ea.Scalars("Game/success_rate")]
    assert steps == [0, 1, 2, 3]
    assert "Episode_Reward/prediction" in ea.Tags()["scalars"]


def test_resume_round_trip_same_actions_and_counters(tmp_path):
    cfg = tiny_cfg()
    run = str(tmp_path / "run")
    lines = []

    def killer(*args, **kw):
        lines.append(args[0])
        if len(lines) == 3:  # killed in the middle of phase 2 (after its first iteration was saved)
            raise KeyboardInterrupt

    r = SelfPlayRunner(cfg, run, "cpu", num_games=16, print_fn=killer, check_for_nan=True)
    with pytest.raises(KeyboardInterrupt):
        r.learn(phases=2, iterations=2)
    ck = load_checkpoint(run)
    assert (ck["phase"], ck["iter_in_phase"]) == (1, 1)
    assert ck["plan"] == {"phases": 2, "iterations": 2, "warmup": 0}
    assert ck["iterations"] == {"pursuer": 2, "evader": 1}
    # a fixed batch of observations: the resumed policy acts exactly as the saved one
    obs = r.envs["evader"].get_observations()
    with torch.inference_mode():
        saved = r.algs["evader"].get_policy()(obs).clone()
    r.close()
    r2 = SelfPlayRunner.resume(run, "cpu", print_fn=lambda *a, **k: None, check_for_nan=True)
    with torch.inference_mode():
        again = r2.algs["evader"].get_policy()(obs)
    assert torch.equal(saved, again)
    assert r2.game.curriculum.state_dict()["episodes"] == ck["curriculum"]["episodes"]
    hist = r2.learn(phases=2, iterations=2)
    r2.close()
    assert [row["sides"][0] for row in hist] == ["evader"]  # only the missing iteration ran
    assert r2.iterations == {"pursuer": 2, "evader": 2}
    assert load_checkpoint(run)["phase"] == 2


def test_checkpoint_of_another_task_is_refused(tmp_path):
    r = SelfPlayRunner(tiny_cfg(), str(tmp_path / "run"), "cpu", num_games=4, print_fn=lambda *a, **k: None, check_for_nan=True)
    r.save(str(tmp_path / "c.pt"))
    with pytest.raises(ConfigError, match="orbit_2v1.*not 'orbit_3v1'"):
        load_checkpoint(str(tmp_path / "c.pt"), expect_task="orbit_3v1")
    r3 = SelfPlayRunner(tiny_cfg("orbit_3v1"), None, "cpu", num_games=4, print_fn=lambda *a, **k: None, check_for_nan=True)
    with pytest.raises(ConfigError, match="observation layout"):
        r3.load_state_dict(load_checkpoint(str(tmp_path / "c.pt")))


def test_old_checkpoint_config_takes_the_defaults_of_newer_keys(tmp_path):
    r = SelfPlayRunner(tiny_cfg("drone_2v1"), None, "cpu", num_games=4, print_fn=lambda *a, **k: None)
    sd = r.state_dict()
    del sd["cfg"]["drone"]["evader_speed_max"], sd["cfg"]["ppo"]["reward_scale"]  # as written before these keys
    torch.save(sd, tmp_path / "old.pt")
    ck = load_checkpoint(str(tmp_path / "old.pt"), expect_task="drone_2v1")
    assert ck["cfg"]["drone"]["evader_speed_max"] == 10.0 and ck["cfg"]["ppo"]["reward_scale"] == 1.0
    assert ck["cfg"]["drone"]["speed_max"] == r.cfg["drone"]["speed_max"]  # present values are kept


def test_reward_scale_and_value_clipping_reach_the_learner():
    """The learner stores reward_scale x the game's reward; the logs keep game units."""
    runs = {}
    for scale in (1.0, 0.25):
        torch.manual_seed(0)
        cfg = tiny_cfg(extra=[f"ppo.reward_scale={scale}", "ppo.use_clipped_value_loss=false"])
        r = SelfPlayRunner(cfg, None, "cpu", num_games=8, seed=5, print_fn=lambda *a, **k: None)
        assert r.algs["pursuer"].use_clipped_value_loss is False
        torch.manual_seed(0)
        roll = r._rollout(("pursuer",))
        runs[scale] = (r.algs["pursuer"].storage.rewards.clone(), float(roll["pursuer"]["terms"].abs().sum()))
    (r1, t1), (r2, t2) = runs[1.0], runs[0.25]
    assert r1.abs().sum() > 0
    torch.testing.assert_close(r2, 0.25 * r1)
    assert t1 == pytest.approx(t2)  # the logged reward terms are the game's, unscaled


def test_output_gain_scales_the_initial_output_layer():
    """policy.output_gain multiplies the actor's last-layer weights at construction and zeroes its bias;
    the hidden layers, the critic and the std are PyTorch's / RSL-RL's as with the gain of 1."""
    nets = {}
    for gain in (1.0, 0.01):
        # the MLP actor alone: a residual one adds the law's command to this output (tests/test_residual.py)
        r = SelfPlayRunner(tiny_cfg("drone_2v1", extra=[f"policy.output_gain={gain}", "policy.residual_scale=0"]), None,
                           "cpu", num_games=8, seed=3, print_fn=lambda *a, **k: None)
        nets[gain] = {s: (r.algs[s].get_policy(), r.algs[s].critic, r.envs[s].get_observations())
                      for s in ("pursuer", "evader")}
    for s in ("pursuer", "evader"):
        (a1, c1, obs), (a2, c2, _) = nets[1.0][s], nets[0.01][s]
        l1 = [m for m in a1.mlp.modules() if isinstance(m, torch.nn.Linear)]
        l2 = [m for m in a2.mlp.modules() if isinstance(m, torch.nn.Linear)]
        torch.testing.assert_close(l2[-1].weight, 0.01 * l1[-1].weight)
        assert torch.count_nonzero(l2[-1].bias) == 0 and torch.count_nonzero(l1[-1].bias) > 0
        for x, y in zip(l1[:-1], l2[:-1]):
            torch.testing.assert_close(x.weight, y.weight)
        for x, y in zip(c1.parameters(), c2.parameters()):
            torch.testing.assert_close(x, y)
        with torch.no_grad():
            m1, m2 = a1(obs).abs().max(), a2(obs).abs().max()
        assert m2 < 0.02 * m1 + 1e-6  # the untrained mean action is about a hundredth as large


@pytest.mark.parametrize("mode", ["stochastic", "deterministic"])
def test_opponent_actions_mode(mode):
    """A frozen opponent samples from its policy or plays the policy's mean, as selfplay.opponent_actions says."""
    r = SelfPlayRunner(tiny_cfg(extra=[f"selfplay.opponent_actions={mode}"]), None, "cpu", num_games=64, seed=2,
                       print_fn=lambda *a, **k: None)
    obs = r.envs["pursuer"].opponent_observations()  # what the evader opponent of the pursuers' env sees
    act = r.opponent_fn("evader")
    with torch.no_grad():
        a1, a2 = act(obs), act(obs)
        mean = r.opponents["evader"](obs)
    if mode == "deterministic":
        torch.testing.assert_close(a1, mean)
        torch.testing.assert_close(a2, mean)
    else:
        assert not torch.allclose(a1, a2)
        assert float((a1 - mean).std()) == pytest.approx(r.cfg["policy"]["init_std"], rel=0.3)


def test_mean_return_sums_whole_games_across_rollouts():
    """Train/mean_return is the mean over the games that ended of their whole return, also for games
    longer than one rollout (here 10 decisions over rollouts of 4)."""
    cfg = tiny_cfg(extra=["train.num_steps_per_env=4", "game.horizon=6000.0"])  # 10 decisions of 600 s
    r = SelfPlayRunner(cfg, None, "cpu", num_games=8, seed=4, print_fn=lambda *a, **k: None)
    env = r.envs["pursuer"]
    seen, step = [], env.step

    def recording_step(*a, **k):
        out = step(*a, **k)
        seen.append((out[1].clone(), out[2].clone()))
        return out

    env.step = recording_step
    logged = [r._iteration(("pursuer",))["pursuer"]["mean_return"] for _ in range(6)]
    ret = torch.zeros(env.num_envs, dtype=torch.float64)
    want = []
    for k in range(6):  # the same bookkeeping, in float64, from the recorded rewards
        tot, n = 0.0, 0
        for rew, done in seen[4 * k:4 * k + 4]:
            ret += rew.double()
            d = done.bool()
            tot, n = tot + float(ret[d].sum()), n + int(d.sum())
            ret[d] = 0.0
        want.append(tot / max(n, 1))
    assert sum(1 for w in want if w != 0.0) >= 2  # games ended in several rollouts
    assert logged == pytest.approx(want, rel=1e-4, abs=1e-3)


def test_simultaneous_mode_updates_both_sides_each_iteration(tmp_path):
    cfg = tiny_cfg(extra=["selfplay.mode=simultaneous"])
    r = SelfPlayRunner(cfg, str(tmp_path / "run"), "cpu", num_games=8, print_fn=lambda *a, **k: None, check_for_nan=True)
    before = {s: [p.clone() for p in r.algs[s].get_policy().parameters()] for s in ("pursuer", "evader")}
    r.learn(phases=1, iterations=2)
    r.close()
    assert r.iterations == {"pursuer": 2, "evader": 2}
    for s in ("pursuer", "evader"):
        after = list(r.algs[s].get_policy().parameters())
        assert any(not torch.equal(a, b) for a, b in zip(before[s], after)), s


def test_vecenv_contract_shapes_fresh_tensors_and_time_outs():
    cfg = load_task("orbit_3v1", ["curriculum.enabled=false"])
    G, n = 32, 3
    game = Game(cfg, G, "cpu")
    pe, ee = TeamVecEnv(game, "pursuer"), TeamVecEnv(game, "evader")
    assert (pe.num_envs, ee.num_envs, pe.num_actions) == (G * n, G, 3)
    assert pe.max_episode_length == 100
    o = pe.get_observations()
    assert o["policy"].shape == (G * n, game.obs_dim) and o["critic"].shape == (G * n, game.critic_dim)
    assert ee.get_observations()["policy"].shape == (G, game.obs_dim)
    zeros_e = torch.zeros(G, 3)
    seen_done = False
    prev = None
    for step in range(101):
        obs, rew, dones, extras = pe.step(torch.zeros(G * n, 3), opponent_actions=zeros_e)
        assert rew.shape == (G * n,) and dones.shape == (G * n,)
        assert extras["time_outs"].shape == (G * n,) and not extras["time_outs"].any()
        # fresh tensors: no storage shared with the engine or the previous step
        assert obs["policy"].data_ptr() != game.t.obs_p.data_ptr() and rew.data_ptr() != game.t.rew_p.data_ptr()
        if prev is not None:
            assert obs["policy"].data_ptr() != prev.data_ptr()
        prev = obs["policy"]
        # the pursuers of one game share its done flag; t_f ends are dones, not time-outs
        assert torch.equal(dones.view(G, n), game.t.done.view(G, 1).expand(G, n))
        seen_done |= bool(dones.any())
        # rewards of a side match the engine's sum of weighted terms
        assert torch.allclose(rew.view(G, n), game.t.terms[:, :n].sum(-1), atol=1e-5)
    assert seen_done
    log = extras["log"]
    for key in ("/reward/prediction", "/reward/terminal", "/game/success_rate", "/game/rate_collision",
                "/game/rate_keepin", "/game/capture_time", "/game/dv_pursuers", "/curriculum/L"):
        assert isinstance(log[key], torch.Tensor) and log[key].device == game.t.obs_p.device, key
    st = game.read_stats(reset=False)
    assert float(log["/game/success_rate"]) == pytest.approx(st["success_rate"], abs=1e-6)
    assert float(log["/game/dv_pursuers"]) == pytest.approx(st["dv_pursuers"], rel=1e-5)
    causes = set(game.t.cause.tolist()) | {K.TIMEOUT}
    assert causes <= set(range(len(K.CAUSES)))
    # every game ended by the horizon (t_f = 100 decisions) at the latest
    assert game.read_stats()["games"] >= G


def test_bad_actions_get_clear_errors():
    game = Game(load_task("orbit_2v1"), 4, "cpu")
    env = TeamVecEnv(game, "pursuer", opponent=lambda obs: torch.zeros(4, 3))
    with pytest.raises(ValueError, match=r"shape \(8, 3\)"):
        env.step(torch.zeros(4, 3))
    with pytest.raises(TypeError, match="float32"):
        env.step(torch.zeros(8, 3, dtype=torch.float64))
    with pytest.raises(TypeError, match="torch.Tensor"):
        env.step([[0.0, 0.0, 0.0]] * 8)
    bad = torch.zeros(8, 3)
    bad[0, 0] = float("nan")
    bad[3, 2] = float("inf")
    obs, rew, _, _ = env.step(bad)
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()
    assert game.read_stats()["bad_actions"] == 2


def test_config_errors_name_key_and_file(tmp_path):
    with pytest.raises(ConfigError, match=r"--set game.dv_maxx=3: unknown key 'game.dv_maxx'"):
        load_task("orbit_2v1", ["game.dv_maxx=3"])
    with pytest.raises(ConfigError, match=r"key 'game.pursuer_u_max': must be >="):
        load_task("orbit_2v1", ["game.pursuer_u_max=-1"])
    bad = tmp_path / "bad.yaml"
    bad.write_text(open(os.path.join(os.path.dirname(__file__), "..", "tasks", "orbit_2v1.yaml")).read()
                   + "\nrewards:\n  phii: 3\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: unknown key 'rewards.phii'"):
        load_task(str(bad))
    assert load_task("orbit_2v1", ["ppo.learning_rate=3e-4"])["ppo"]["learning_rate"] == 3e-4  # not the string '3e-4'
    with pytest.raises(ConfigError, match=r"key 'ppo.reward_scale': must be >="):
        load_task("orbit_2v1", ["ppo.reward_scale=0"])
    with pytest.raises(ConfigError, match="unknown task 'nope'.*orbit_2v1"):
        load_task("nope")
    with pytest.raises(ConfigError, match="unknown preset"):
        load_task("orbit_2v1", preset="nope")
    assert load_task("orbit_2v1", preset="paper")["curriculum"]["tp"] == [5.0, 10.0]
    base = load_task("orbit_2v1", ablation="baseline")
    assert base["curriculum"]["enabled"] is False and base["curriculum"]["tp"] == [0.0, 0.0]


def test_run_cli_rejects_bad_arguments(capsys):
    from train.run import main

    assert main(["--task", "orbit_2v1", "--set", "game.nope=1", "--log_dir", "/tmp/pewarp_cli_test"]) == 2
    assert "unknown key 'game.nope'" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--task", "orbit_2v1", "--num_games", "0"])


def test_cli_kill_and_resume_keeps_the_plan(tmp_path, capsys):
    """train/run.py interrupted mid-phase, then --resume: it finishes the planned phases x iterations."""
    import train.run as run_cli

    lines = []
    orig = SelfPlayRunner.__init__

    def init(self, *a, **kw):
        orig(self, *a, **kw)

        def printer(*args, **k):
            lines.append(args[0])
            if len(lines) == 3:
                raise KeyboardInterrupt

        self.print = printer

    args = ["--task", "orbit_2v1", "--num_games", "8", "--phases", "2", "--iterations", "2", "--log_dir",
            str(tmp_path), "--run_name", "r"] + sum((["--set", o] for o in TINY), [])
    SelfPlayRunner.__init__ = init
    try:
        assert run_cli.main(args) == 130
    finally:
        SelfPlayRunner.__init__ = orig
    assert "continue with --resume" in capsys.readouterr().err
    run = str(tmp_path / "r")
    assert run_cli.main(["--resume", run]) == 0
    ck = load_checkpoint(run)
    assert (ck["phase"], ck["iterations"]) == (2, {"pursuer": 2, "evader": 2})


# ----------------------------------------------------------------------------- anchors, warm-up, curriculum


def test_anchors_play_their_share_of_games_with_the_reference_actions():
    """anchor_prob of the games play a scripted opponent (split evenly among the anchors), the rest the snapshot."""
    from pewarp.opponents import make_reference

    cfg = tiny_cfg(extra=["selfplay.anchor_prob=0.5", "selfplay.pursuer_anchors=[idle, flee]",
                          "selfplay.evader_anchors=[guidance]", "selfplay.opponent_actions=deterministic"])
    r = SelfPlayRunner(cfg, None, "cpu", num_games=16, seed=3, print_fn=lambda *a, **k: None)
    n = r.game.num_pursuers
    # the pursuers learn: 8 of 16 games against scripted evaders, 4 idle and 4 fleeing, evader rows
    groups = r.anchor_groups("pursuer", 0.5, phase=1)
    assert [len(rows) for _, rows in groups] == [4, 4]
    games = torch.cat([rows for _, rows in groups])
    assert len(set(games.tolist())) == 8
    # the same phase draws the same games (a resumed phase), another phase others
    again = torch.cat([rows for _, rows in r.anchor_groups("pursuer", 0.5, phase=1)])
    other = torch.cat([rows for _, rows in r.anchor_groups("pursuer", 0.5, phase=2)])
    assert torch.equal(games, again) and not torch.equal(games, other)
    obs = r.envs["pursuer"].opponent_observations()
    act = r.opponent_fn("evader", groups)
    with torch.inference_mode():
        a = act(obs)
        snap = r.opponents["evader"](obs)
        flee = make_reference("flee", "evader", cfg)(obs["policy"][groups[1][1]])
    idle_rows, flee_rows = groups[0][1], groups[1][1]
    assert torch.all(a[idle_rows] == 0.0)
    torch.testing.assert_close(a[flee_rows], flee)
    assert float(flee.norm(dim=1).min()) > 0.1  # the fleeing evader does thrust
    rest = torch.ones(16, dtype=torch.bool)
    rest[games] = False
    torch.testing.assert_close(a[rest], snap[rest])
    # the evader learns: the guidance pursuers take every pursuer row of their games
    g2 = r.anchor_groups("evader", 0.25, phase=0)
    (ref, rows), = g2
    assert len(rows) == 4 * n and torch.equal(rows.view(-1, n) // n, (rows.view(-1, n) // n)[:, :1].expand(-1, n))
    pobs = r.envs["evader"].opponent_observations()
    with torch.inference_mode():
        ap = r.opponent_fn("pursuer", g2)(pobs)
        want = make_reference("guidance", "pursuer", cfg)(pobs["policy"][rows])
    torch.testing.assert_close(ap[rows], want)


def test_warmup_then_evader_first_and_curriculum_by_iterations():
    """The warm-up trains the pursuers against the anchors alone; then the evader goes first; the cone
    moves with the run's iterations and reaches the final values at curriculum.until of the run."""
    cfg = tiny_cfg(extra=["curriculum.by=iterations", "curriculum.until=0.5", "selfplay.warmup_iterations=2",
                          "selfplay.anchor_prob=0.25"])
    r = SelfPlayRunner(cfg, None, "cpu", num_games=16, seed=5, print_fn=lambda *a, **k: None)
    seen = []
    r.learn(phases=2, iterations=1, callback=lambda run, row: seen.append(
        (row["sides"], row["curriculum"]["L"], run.envs[row["sides"][0]].opponent)))
    assert [s for s, _, _ in seen] == [("pursuer",), ("pursuer",), ("evader",), ("pursuer",)]
    c = cfg["curriculum"]
    L0, L1 = c["L"]
    # iteration k (0-based) of 4 trains at progress k / (0.5 * 4), clipped at 1
    for k, (_, L, _) in enumerate(seen):
        assert L == pytest.approx(L0 + (L1 - L0) * min(1.0, k / 2.0), rel=1e-5), k
    tags = [x["tag"] for x in r.pool.snapshots["pursuer"]]
    assert tags == ["init", "warmup", "phase2"]
    # during the warm-up every game is anchored: the frozen evader is never asked
    obs = r.envs["pursuer"].opponent_observations()
    calls = []
    r.opponents["evader"].register_forward_hook(lambda *a: calls.append(1))
    warm = r.opponent_fn("evader", r.anchor_groups("pursuer", 1.0, 0))
    with torch.inference_mode():
        warm(obs)
    assert not calls


def test_retired_keys_are_refused_in_task_files_and_dropped_from_old_checkpoints(tmp_path):
    """rewards.keepin_win and train.cuda.curriculum_episodes are gone: a task file that sets one is one error
    naming it and why; a checkpoint written before loads, the key dropped from its stored config."""
    import yaml

    from pewarp.config import TASKS_DIR

    raw = yaml.safe_load(open(os.path.join(TASKS_DIR, "orbit_2v1.yaml")))
    raw["rewards"]["keepin_win"] = True
    path = tmp_path / "old.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r"old.yaml: key 'rewards.keepin_win' was retired: paying the pursuers"):
        load_task(str(path))
    r = SelfPlayRunner(tiny_cfg(), None, "cpu", num_games=4, print_fn=lambda *a, **k: None)
    state = r.state_dict()
    state["cfg"]["rewards"]["keepin_win"] = True
    state["cfg"]["train"]["cuda"]["curriculum_episodes"] = 800000
    torch.save(state, tmp_path / "old.pt")
    ck = load_checkpoint(str(tmp_path / "old.pt"))
    assert "keepin_win" not in ck["cfg"]["rewards"] and "curriculum_episodes" not in ck["cfg"]["train"]["cuda"]
