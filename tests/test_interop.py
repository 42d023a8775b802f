"""pewarp.interop: PettingZoo's own API and seed tests, the Gymnasium vector-env checks that apply, and the
adapters' observations, rewards and game ends against a ``Game`` stepped directly with the same actions."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest
import torch

pytest.importorskip("pettingzoo")
pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import data_equivalence  # noqa: E402
from gymnasium.utils.passive_env_checker import check_action_space, check_observation_space  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from pewarp import inference as I  # noqa: E402
from pewarp import opponents as O  # noqa: E402
from pewarp.config import load_task  # noqa: E402
from pewarp.engine import Game  # noqa: E402
from pewarp.export import make_contract  # noqa: E402
from pewarp.game import kernels as K  # noqa: E402
from pewarp.interop import OneSideVectorEnv, ParallelGameBatch, PursuitEvasionParallelEnv  # noqa: E402
from pewarp.rl.vecenv import observation_view  # noqa: E402
from _helpers import still_evader_capture_rate  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TASKS = ["orbit_2v1", "drone_2v1"]


def direct_game(task: str, G: int, device: str, seed: int) -> Game:
    """The engine as the adapters set it up by default: the final cone, reset with ``seed``."""
    g = Game(load_task(task), G, device, seed)
    g.curriculum.set_final()
    g.reset(seed)
    return g


def random_actions(rng: np.random.Generator, agents) -> dict:
    return {a: rng.uniform(-1, 1, 3).astype(np.float32) for a in agents}


# ---------------------------------------------------------------------------------------------------- PettingZoo
@pytest.mark.parametrize("task", TASKS)
def test_pettingzoo_api_and_seed_tests(task, device):
    env = PursuitEvasionParallelEnv(task, device=device)
    parallel_api_test(env, num_cycles=400)
    parallel_seed_test(lambda: PursuitEvasionParallelEnv(task, device=device), num_cycles=400)
    n = load_task(task)["game"]["num_pursuers"]
    assert env.possible_agents == [f"pursuer_{i}" for i in range(n)] + ["evader"]


@pytest.mark.parametrize("task", TASKS)
def test_pettingzoo_equals_the_engine(task, device):
    """Observations, rewards and the game end through the ParallelEnv are the engine's for the same seed and
    actions; the end is a termination of every agent (t_f too), never a truncation, with its cause in infos."""
    seed = 7
    env = PursuitEvasionParallelEnv(task, device=device, seed=seed)
    game = direct_game(task, 1, device, seed)
    n = game.num_pursuers
    rng = np.random.default_rng(3)
    causes = []
    for episode in range(3):
        obs, infos = env.reset(seed=seed + episode)
        game.reset(seed + episode)
        assert infos == {a: {} for a in env.possible_agents}
        for i in range(n):
            np.testing.assert_array_equal(obs[f"pursuer_{i}"], game.t.obs_p[i].cpu().numpy())
        np.testing.assert_array_equal(obs["evader"], game.t.obs_e[0].cpu().numpy())
        for k in range(game.horizon_steps):
            act = random_actions(rng, env.agents)
            a = torch.tensor(np.stack([act[f"pursuer_{i}"] for i in range(n)] + [act["evader"]]))
            game.set_actions("pursuer", a[:n].to(game.t.actions.device))
            game.set_actions("evader", a[n:].to(game.t.actions.device))
            game.step()
            obs, rew, term, trunc, infos = env.step(act)
            for i in range(n):
                assert rew[f"pursuer_{i}"] == game.t.rew_p[i].item()
            assert rew["evader"] == game.t.rew_e.item()
            assert not any(trunc.values())
            done = bool(game.t.done.item())
            assert all(v == done for v in term.values())
            if done:
                cause = K.CAUSES[int(game.t.cause.item())]
                assert all(i == {"cause": cause, "decisions": k + 1} for i in infos.values())
                assert env.agents == []
                causes.append(cause)
                break
            for i in range(n):
                np.testing.assert_array_equal(obs[f"pursuer_{i}"], game.t.obs_p[i].cpu().numpy())
            np.testing.assert_array_equal(obs["evader"], game.t.obs_e[0].cpu().numpy())
            assert all(env.observation_space(a).contains(o) for a, o in obs.items())
        else:
            pytest.fail("t_f did not end the game")
    assert causes and set(causes) <= set(K.CAUSES[1:])


def _terminal_reference(task: str, cfg: dict, pre: dict, game: Game, side: str) -> np.ndarray:
    """The final state's observation built independently: NumPy ``build_observation`` of ``final_pos``/
    ``final_vel``, the orbit's keep-in reference from the float64 reference step of the pre-step state."""
    ref_pos = None
    if cfg["domain"] == "orbit":
        from pewarp.reference import reference_step

        cur = game.t.curriculum.cpu().numpy().astype(float)
        r = reference_step({k: pre[k] for k in ("pos", "vel", "ref_pos", "ref_vel", "step_count")},
                           pre["actions"], cfg, tuple(cur))
        assert K.CAUSES[int(r["cause"][0])] == K.CAUSES[int(game.t.cause.item())]
        ref_pos = r["ref_pos"]
    cur = game.t.curriculum.cpu().numpy()
    return I.build_observation(make_contract(cfg, side), game.t.final_pos.cpu().numpy(),
                               game.t.final_vel.cpu().numpy(), ref_pos=ref_pos, step=pre["step_count"] + 1,
                               L=float(cur[0]), theta=float(cur[1]), obstacles=pre["obstacles"], side=side)


@pytest.mark.parametrize("task", TASKS)
def test_pettingzoo_terminal_observation_is_the_final_state(task, device):
    """At the end the observation is the final state's (not the next game's first, which the engine returns)."""
    env = PursuitEvasionParallelEnv(task, device=device, seed=11)
    game = direct_game(task, 1, device, 11)
    cfg, n = env.cfg, game.num_pursuers
    rng = np.random.default_rng(5)
    seen = set()
    for episode in range(4):
        env.reset(seed=11 + episode)
        game.reset(11 + episode)
        while env.agents:
            act = random_actions(rng, env.agents)
            a = torch.tensor(np.stack([act[f"pursuer_{i}"] for i in range(n)] + [act["evader"]]))
            t = game.t
            pre = {"pos": t.pos.cpu().numpy().astype(float), "vel": t.vel.cpu().numpy().astype(float),
                   "ref_pos": t.ref_pos.cpu().numpy().astype(float), "ref_vel": t.ref_vel.cpu().numpy().astype(float),
                   "step_count": t.step_count.cpu().numpy().copy(), "obstacles": t.obstacles.cpu().numpy().copy(),
                   "actions": a.numpy().reshape(1, n + 1, 3).astype(float)}
            t.actions.copy_(a.view(1, n + 1, 3).to(t.actions.device))
            game.step()
            obs, rew, term, trunc, infos = env.step(act)
        cause = infos["evader"]["cause"]
        seen.add(cause)
        want_p = _terminal_reference(task, cfg, pre, game, "pursuer")
        want_e = _terminal_reference(task, cfg, pre, game, "evader")
        for i in range(n):
            np.testing.assert_allclose(obs[f"pursuer_{i}"], want_p[i], atol=2e-4, rtol=1e-4)
        np.testing.assert_allclose(obs["evader"], want_e[0], atol=2e-4, rtol=1e-4)
        tl = 6 * n + 6  # time_left, found by name below
        cols = env.observation_columns("evader")
        assert cols[tl]["name"] == "time_left"
        assert obs["evader"][tl] == pytest.approx(1.0 - infos["evader"]["decisions"] / game.horizon_steps, abs=1e-6)
        assert game.t.obs_e[0, tl].item() == 1.0  # the engine's observation is the next game's first
        if cause == "keepin":  # the evader's final keep-in offset is outside its zone (what ended the game)
            off = obs["evader"][6 * n:6 * n + 3]
            assert (np.linalg.norm(off) if cfg["domain"] == "orbit" else np.abs(off).max()) > 1.0
    assert seen


def test_pettingzoo_batch_is_game_by_game(device):
    """A batch of G games: game g is game g of Game(cfg, G, seed); a finished game leaves and waits."""
    task, G, seed = "orbit_2v1", 3, 4
    batch = ParallelGameBatch(task, G, device=device, seed=seed)
    game = direct_game(task, G, device, seed)
    n = game.num_pursuers
    obs, infos = batch.reset(seed=seed)
    for g in range(G):
        np.testing.assert_array_equal(obs[g]["evader"], game.t.obs_e[g].cpu().numpy())
    rng = np.random.default_rng(0)
    ended = [False] * G
    for k in range(game.horizon_steps):
        acts = [random_actions(rng, batch.agents[g]) if batch.agents[g] else {} for g in range(G)]
        a = torch.zeros(G, n + 1, 3)
        for g in range(G):
            for j, name in enumerate(batch.possible_agents):
                if name in acts[g]:
                    a[g, j] = torch.from_numpy(acts[g][name])
        game.t.actions.copy_(a.to(game.t.actions.device))
        game.step()
        obs, rew, term, trunc, infos = batch.step(acts)
        for g in range(G):
            if ended[g]:
                assert obs[g] == rew[g] == term[g] == {} and batch.agents[g] == []
                continue
            assert rew[g]["evader"] == game.t.rew_e[g].item()
            assert rew[g]["pursuer_1"] == game.t.rew_p[g * n + 1].item()
            if game.t.done[g].item():
                ended[g] = True
                assert infos[g]["pursuer_0"]["cause"] == K.CAUSES[int(game.t.cause[g].item())]
            else:
                np.testing.assert_array_equal(obs[g]["pursuer_0"], game.t.obs_p[g * n].cpu().numpy())
        if all(ended):
            break
    assert all(ended)
    with pytest.raises(RuntimeError, match="reset"):
        batch.step([{}] * G)


def test_pettingzoo_bad_input_is_a_clear_error():
    env = PursuitEvasionParallelEnv("orbit_2v1")
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=0)
    ok = {a: np.zeros(3, np.float32) for a in env.agents}
    with pytest.raises(ValueError, match=r"unknown agent 'pursuer_7'.*pursuer_0, pursuer_1, evader"):
        env.step({**ok, "pursuer_7": np.zeros(3)})
    with pytest.raises(ValueError, match="no action for evader"):
        env.step({k: v for k, v in ok.items() if k != "evader"})
    with pytest.raises(ValueError, match="action of pursuer_1 is not finite"):
        env.step({**ok, "pursuer_1": np.array([0.0, np.nan, 0.0])})
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step({**ok, "evader": np.zeros(4)})
    with pytest.raises(ValueError, match="unknown agent"):
        env.observation_space("referee")
    env.step(ok)  # nothing was applied by the refused steps: the game is at its first decision still
    assert env.game.t.step_count.item() == 1


# ---------------------------------------------------------------------------------------------------- Gymnasium
def _obs_rows(game: Game, side: str) -> torch.Tensor:
    return game.t.obs_p if side == "pursuer" else game.t.obs_e


@pytest.mark.parametrize("task,side,opponent", [("orbit_2v1", "pursuer", "ref:flee"),
                                                ("drone_2v1", "pursuer", "ref:flee"),
                                                ("orbit_2v1", "evader", "ref:guidance")])
def test_vector_env_equals_the_engine(task, side, opponent, device):
    """The vector env's observations, rewards and ends are a direct Game's with the same actions and a fresh
    instance of the same reference opponent; finished rows restart in the same step (SAME_STEP autoreset)."""
    G, seed = 8, 5
    env = OneSideVectorEnv(task, side, opponent, num_games=G, device=device, seed=seed, array_type="torch")
    game = direct_game(task, G, device, seed)
    cfg = env.cfg
    other = "evader" if side == "pursuer" else "pursuer"
    opp = O.make_reference(opponent[4:], other, cfg)
    obs, infos = env.reset(seed=seed)
    assert infos == {} and torch.equal(obs, _obs_rows(game, side))
    gen = torch.Generator().manual_seed(2)
    ends = 0
    for k in range(160):  # past the drone horizon (150): its filtered pursuers do not crash
        a = (torch.rand(env.num_envs, 3, generator=gen) * 2 - 1).to(obs.device)
        with torch.inference_mode():
            b = opp(observation_view(game, other)).float()
        game.set_actions(side, a)
        game.set_actions(other, b.contiguous())
        game.step()
        obs, rew, term, trunc, infos = env.step(a)
        assert torch.equal(obs, _obs_rows(game, side))
        assert torch.equal(rew, game.t.rew_p if side == "pursuer" else game.t.rew_e)
        done = game.t.done != 0
        rows = done.repeat_interleave(game.num_pursuers) if side == "pursuer" else done
        assert torch.equal(term, rows) and not trunc.any()
        if rows.any():
            ends += int(done.sum())
            m = rows.cpu().numpy()
            assert (infos["_cause"] == m).all() and (infos["_final_obs"] == m).all()
            names = [K.CAUSES[c] for c in (game.t.cause.repeat_interleave(env.agents_per_game)).tolist()]
            assert list(infos["cause"][m]) == [c for c, mm in zip(names, m) if mm]
            fin = infos["final_obs"][torch.from_numpy(m).to(obs.device)]
            assert not torch.equal(fin, obs[torch.from_numpy(m).to(obs.device)])
        else:
            assert infos == {}
    assert ends > 0, "no game ended: the test did not see an autoreset"


def test_vector_env_gymnasium_checks():
    """What Gymnasium checks of an env, applied to the vector env: spaces, reset seeding, step determinism,
    fresh data, observations inside the space, the dtypes; and its vector wrappers run on it."""
    import gymnasium as gym
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    def make(**kw):
        return OneSideVectorEnv("orbit_2v1", "pursuer", "ref:flee", num_games=6, array_type="numpy", **kw)

    env1, env2 = make(), make()
    check_observation_space(env1.single_observation_space)
    check_action_space(env1.single_action_space)
    assert env1.observation_space == batch_space(env1.single_observation_space, env1.num_envs)
    assert env1.action_space == batch_space(env1.single_action_space, env1.num_envs)
    assert isinstance(env1, gym.vector.VectorEnv) and env1.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    o1, i1 = env1.reset(seed=123)
    o2, i2 = env2.reset(seed=123)
    assert data_equivalence(o1, o2) and data_equivalence(i1, i2)
    o3, _ = env2.reset(seed=124)
    assert not data_equivalence(o1, o3)
    env2.reset(seed=123)
    env1.action_space.seed(9)
    first = None
    for k in range(120):
        a = env1.action_space.sample()
        r1 = env1.step(a)
        r2 = env2.step(a.copy())
        assert data_equivalence(r1, r2), f"step {k} is not deterministic"
        obs, rew, term, trunc, infos = r1
        assert env1.observation_space.contains(obs)
        assert obs.dtype == np.float32 and rew.dtype == np.float32 and term.dtype == bool and trunc.dtype == bool
        assert rew.shape == term.shape == trunc.shape == (env1.num_envs,)
        if first is None:
            first, keep = obs, obs.copy()
        if "final_obs" in infos:
            assert env1.observation_space.contains(np.where(infos["_final_obs"][:, None], infos["final_obs"], 0))
    np.testing.assert_array_equal(first, keep)  # a returned observation is not the engine's buffer
    # reset() without a seed: a new set of games, the same sequence for the same seed
    o4, _ = env1.reset()
    o5, _ = env2.reset()
    assert data_equivalence(o4, o5) and not data_equivalence(o4, o1)
    # Gymnasium's episode statistics wrapper (SAME_STEP aware): returns are the sums of the rewards
    env = RecordEpisodeStatistics(OneSideVectorEnv("orbit_2v1", "evader", "ref:guidance", num_games=4,
                                                   array_type="numpy"))
    env.reset(seed=0)
    total = np.zeros(env.num_envs)
    got = []
    for k in range(env.unwrapped.game.horizon_steps):
        obs, rew, term, trunc, infos = env.step(np.zeros((4, 3), np.float32))
        total += rew
        if "episode" in infos:
            m = infos["_episode"]
            got += list(zip(infos["episode"]["r"][m], total[m]))
            total[m] = 0.0
    assert got and all(r == pytest.approx(t, rel=1e-5) for r, t in got)


@pytest.mark.parametrize("task", TASKS)
def test_next_step_autoreset_plays_every_game_from_its_reset_state(task):
    """AutoresetMode.NEXT_STEP against SAME_STEP on the same games: 5-decision games of still pursuers end together
    by time-out. The step that ends them returns their final observation (SAME_STEP's final_obs) with SAME_STEP's
    rewards and terminations; the next step returns the next games' first observation (what SAME_STEP returned in
    the ending step) with reward 0 and no termination, whatever actions it is given; from then on NEXT_STEP plays
    SAME_STEP's games one step later, observation for observation."""
    from gymnasium.vector import AutoresetMode

    horizon = "game.horizon=" + ("3000" if task.startswith("orbit") else "1.0")  # 5 decisions
    kw = {"num_games": 5, "overrides": [horizon]}
    same = OneSideVectorEnv(task, "pursuer", "ref:idle", **kw)
    nxt = OneSideVectorEnv(task, "pursuer", "ref:idle", autoreset_mode=AutoresetMode.NEXT_STEP, **kw)
    assert nxt.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP and nxt.device == torch.device("cpu")
    np.testing.assert_array_equal(same.reset(seed=5)[0], nxt.reset(seed=5)[0])
    still = np.zeros((same.num_envs, 3), np.float32)
    H = same.game.horizon_steps
    for k in range(H):
        os_, rs, ts, _, inf_s = same.step(still)
        on, rn, tn, _, _ = nxt.step(still)
        np.testing.assert_array_equal(rn, rs)
        np.testing.assert_array_equal(tn, ts)
        if k < H - 1:
            np.testing.assert_array_equal(on, os_)
    assert ts.all() and set(inf_s["cause"]) == {"timeout"}
    np.testing.assert_allclose(on, inf_s["final_obs"], atol=1e-6)  # the final state, in the step that ends it
    first = os_  # SAME_STEP: the next games' first observations, in the ending step
    garbage = np.random.default_rng(1).uniform(-1, 1, (nxt.num_envs, 3)).astype(np.float32)
    on, rn, tn, _, inf_n = nxt.step(garbage)  # the reset step: its actions are ignored
    np.testing.assert_array_equal(on, first)
    assert np.all(rn == 0.0) and not tn.any() and "cause" not in inf_n
    for k in range(3):
        a = np.random.default_rng(10 + k).uniform(-1, 1, (same.num_envs, 3)).astype(np.float32)
        os_, rs, ts, _, _ = same.step(a)
        on, rn, tn, _, _ = nxt.step(a)
        np.testing.assert_array_equal(on, os_)
        np.testing.assert_array_equal(rn, rs)


def test_vector_env_chains_with_gymnasiums_stateful_wrappers_and_trainers_conventions():
    """In NEXT_STEP mode Gymnasium's NormalizeObservation (and RecordEpisodeStatistics with it) wrap the env; render()
    is None and call("render") a None per row (what a trainer that renders every step calls); the end causes of the
    games that ended in a step reach infos["log"] as one-element tensors that sum to one."""
    from gymnasium.vector import AutoresetMode
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    env = OneSideVectorEnv("orbit_2v1", "pursuer", "ref:idle", num_games=4, overrides=["game.horizon=1800"],
                           autoreset_mode=AutoresetMode.NEXT_STEP)
    assert env.render() is None and env.call("render") == (None,) * env.num_envs
    wrapped = RecordEpisodeStatistics(NormalizeObservation(env))
    obs, _ = wrapped.reset(seed=0)
    logs = []
    for _ in range(8):
        obs, rew, term, trunc, infos = wrapped.step(np.zeros((env.num_envs, 3), np.float32))
        assert np.all(np.isfinite(obs))
        if "log" in infos:
            logs.append(infos["log"])
    assert wrapped.env.obs_rms.count > 8 * env.num_envs  # the normalizer saw every step's observations
    assert len(logs) >= 2  # two rounds of 3-decision games ended
    for log in logs:
        assert all(isinstance(v, torch.Tensor) and v.numel() == 1 for v in log.values())
        assert sum(float(v) for v in log.values()) == pytest.approx(1.0)
        assert float(log["Game / timeout rate"]) == 1.0  # still pursuers never catch anything in 3 decisions
    with pytest.raises(ValueError, match="autoreset_mode must be"):
        OneSideVectorEnv("orbit_2v1", "pursuer", "ref:idle", num_games=2, autoreset_mode="later")


def test_vector_env_torch_and_numpy_agree_and_opponent_from_a_checkpoint(tmp_path):
    from pewarp.evaluate import load_policy
    from pewarp.selfplay.runner import SelfPlayRunner

    run = str(tmp_path / "run")
    os.makedirs(run)
    SelfPlayRunner(load_task("orbit_2v1"), run, "cpu", num_games=8, print_fn=lambda *a, **k: None).save()
    et = OneSideVectorEnv(None, "pursuer", run, num_games=4, array_type="torch")  # the task from the run
    en = OneSideVectorEnv("orbit_2v1", "pursuer", os.path.join(run, "checkpoint.pt"), num_games=4, array_type="numpy")
    assert et.cfg["task"] == "orbit_2v1"
    ot, _ = et.reset(seed=1)
    on, _ = en.reset(seed=1)
    assert isinstance(ot, torch.Tensor) and isinstance(on, np.ndarray)
    np.testing.assert_array_equal(ot.numpy(), on)
    frozen = load_policy(run, "evader").fn
    game = direct_game("orbit_2v1", 4, "cpu", 1)
    for k in range(5):
        a = np.full((8, 3), 0.3 * (k % 3 - 1), np.float32)
        rt = et.step(torch.from_numpy(a))
        rn = en.step(a)
        with torch.inference_mode():
            e = frozen(observation_view(game, "evader")).float()
        game.set_actions("pursuer", torch.from_numpy(a))
        game.set_actions("evader", e.contiguous())
        game.step()
        for x, y in zip(rt[:4], rn[:4]):
            np.testing.assert_array_equal(x.numpy(), y)
        np.testing.assert_array_equal(rn[0], game.t.obs_p.numpy())
        np.testing.assert_array_equal(rn[1], game.t.rew_p.numpy())


def test_vector_env_bad_input_is_a_clear_error(tmp_path):
    from pewarp.checkpoint import CheckpointError

    env = OneSideVectorEnv("orbit_2v1", "pursuer", "ref:idle", num_games=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((4, 3), np.float32))
    env.reset(seed=0)
    bad = np.zeros((4, 3), np.float32)
    bad[3, 1] = np.inf
    with pytest.raises(ValueError, match=re.escape("row 3 (pursuer_1 of game 1) is not finite")):
        env.step(bad)
    with pytest.raises(ValueError, match=re.escape("shape (4, 3)")):
        env.step(np.zeros((2, 3), np.float32))
    with pytest.raises(CheckpointError, match="no such file"):
        OneSideVectorEnv("orbit_2v1", "pursuer", str(tmp_path / "missing"))
    with pytest.raises(ValueError, match="plays the pursuer"):
        OneSideVectorEnv("orbit_2v1", "pursuer", "ref:guidance")
    with pytest.raises(ValueError, match="unknown reference"):
        OneSideVectorEnv("orbit_2v1", "pursuer", "ref:nope")
    with pytest.raises(ValueError, match="side must be"):
        OneSideVectorEnv("orbit_2v1", "referee", "ref:idle")
    with pytest.raises(ValueError, match="give the task"):
        OneSideVectorEnv(None, "pursuer", "ref:flee")


def test_observation_bounds_follow_the_layout():
    """The Box bounds are read off the layout's units and clips (one definition): unit '1' in [-1, 1], 'rad' in
    [0, pi], the obstacle distance clipped at its clip_max, the rest unbounded."""
    from pewarp.interop.common import observation_bounds, observation_columns

    for task in ("orbit_3v1", "drone_2v1_obstacles"):
        cfg = load_task(task)
        for side in ("pursuer", "evader"):
            cols = observation_columns(cfg, side)
            low, high = observation_bounds(cfg, side)
            assert len(cols) == K.obs_dims_of(cfg)[0] == low.shape[0]
            by = {c["name"]: (lo, hi) for c, lo, hi in zip(cols, low, high)}
            assert by["time_left"] == (-1, 1) and by["cone_axis_z"] == (-1, 1)
            assert by["cone_theta"] == (0, np.float32(np.pi))
            assert by["evader_vel_x"] == (-np.inf, np.inf)
            if "obstacle_dist" in by:
                assert by["obstacle_dist"] == (-np.inf, 10.0)


def test_cleanrl_style_example_learns_to_capture_a_still_evader():
    """The CleanRL-style PPO loop of docs/interop.md, as written (its settings; 64 games, 80 iterations, torch
    seeded), against ref:idle at a quarter of the way through the curriculum (cone="curriculum", progress 0.25)
    instead of ref:flee at the final cone: it learns. Its deterministic actor, scored over the first 256 pursuer
    rows whose game ended, captures at least 95% of them, where pursuers that do not thrust capture under 60% (the
    drift of the start brings some in) and the same actor before training under half (measured: 100%, 40% and 19%;
    torch seeds 0 and 1 both 100% at 80 iterations on the 2-core AVX2 CPU, where 60 iterations of seed 0 gave 49%
    under orbit_2v1's capped fuel price and 100% before the cap)."""
    text = open(os.path.join(REPO, "docs", "interop.md")).read()
    m = re.search(r"<!-- interop-example -->\s*```python\n(.*?)```", text, re.S)
    assert m, "docs/interop.md lost its interop example"
    code = m.group(1)
    assert "ITERATIONS = " in code and "NUM_GAMES = " in code and 'opponent="ref:flee"' in code
    assert "obs, _ = env.reset(seed=0)" in code
    code = code.replace('opponent="ref:flee"', 'opponent="ref:idle", cone="curriculum"')
    code = code.replace("obs, _ = env.reset(seed=0)", "env.game.curriculum.set_progress(0.25)\nobs, _ = env.reset(seed=0)")
    code = re.sub(r"NUM_GAMES = \d+", "NUM_GAMES = 64", code)

    def actor_after(iterations):
        lines = []
        torch.manual_seed(0)
        ns = {"print": lambda *a, **k: lines.append(" ".join(map(str, a)))}
        exec(compile(re.sub(r"ITERATIONS = \d+", f"ITERATIONS = {iterations}", code), "docs/interop.md", "exec"), ns)
        assert len(lines) == iterations and all(s.startswith(f"iteration {i}: reward ") for i, s in enumerate(lines))
        return ns["actor"]

    still = still_evader_capture_rate(lambda obs: torch.zeros(obs.shape[0], 3))
    before, after = still_evader_capture_rate(actor_after(0)), still_evader_capture_rate(actor_after(80))
    assert still < 0.6 and before < 0.5 and after >= 0.95, (still, before, after)
