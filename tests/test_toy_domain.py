"""A domain is one package: the test-only toy domain (tests/toy_domain, a planar double integrator) registered
with ``pewarp.dynamics.register_domain`` trains, evaluates and exports through the shared code alone.

The toy's rules and Warp functions are all it adds (no shared edit names it); ``tests/toy_2v1.yaml`` is its task.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

from pewarp import dynamics
from pewarp.config import ConfigError, load_task
from pewarp.game import kernels as K

HERE = os.path.dirname(os.path.abspath(__file__))
TOY_TASK = os.path.join(HERE, "toy_2v1.yaml")
QUIET = {"print_fn": lambda *a, **k: None}


@pytest.fixture(scope="module")
def toy():
    """The toy domain registered for this module's tests (forgotten afterwards)."""
    dynamics.register_domain("toy", "toy_domain")
    yield "toy"
    dynamics.unregister_domain("toy")


@pytest.fixture(scope="module")
def cfg(toy):
    return load_task(TOY_TASK)


@pytest.fixture(scope="module")
def run(cfg, tmp_path_factory):
    """A tiny trained toy run: 16 games, one pursuer phase of one iteration and one evader phase of one."""
    from pewarp.selfplay.runner import SelfPlayRunner

    run_dir = str(tmp_path_factory.mktemp("toy") / "run")
    r = SelfPlayRunner(cfg, run_dir, "cpu", num_games=16, check_for_nan=True, **QUIET)
    r.write_config()
    hist = r.learn(phases=2, iterations=1)
    r.close()
    return r, run_dir, hist


# ------------------------------------------------------------------ the registry


def test_registry_and_config_validation(toy):
    assert dynamics.domains()[:2] == ("orbit", "drone") and "toy" in dynamics.DOMAINS
    assert dynamics.get_rules("toy").NAME == "toy"
    assert dynamics.get_domain("toy").NAME == "toy"
    dynamics.register_domain("toy", "toy_domain")  # the same package again: a no-op
    with pytest.raises(ValueError, match="already registered"):
        dynamics.register_domain("toy", "pewarp.dynamics.drone")
    with pytest.raises(ValueError, match="built in"):
        dynamics.register_domain("drone", "toy_domain")
    with pytest.raises(ValueError, match="its NAME is 'drone'"):
        dynamics.register_domain("drone2", "pewarp.dynamics.drone")
    with pytest.raises(ValueError, match="unknown domain 'nope': valid domains are orbit, drone, toy"):
        dynamics.get_rules("nope")
    with pytest.raises(ConfigError, match="key 'domain': must be one of orbit, drone, toy"):
        load_task(TOY_TASK, ["domain=nope"])
    # the built-in drone's scripted pursuit accepts the toy by capability; CW guidance needs a mean motion
    from pewarp import opponents

    c = load_task(TOY_TASK)
    assert callable(opponents.make_reference("guidance", "pursuer", c))
    assert [dynamics.circular_orbit(dynamics.get_rules(d)) for d in ("orbit", "drone", "toy")] == [True, False, False]
    with pytest.raises(ValueError, match="Clohessy-Wiltshire relative motion"):
        opponents.make_reference("cw", "pursuer", c)
    with pytest.raises(ValueError, match="acceleration control in a fixed frame"):
        opponents.pure_pursuit_pursuer(load_task("orbit_2v1"))


def test_unregistered_toy_is_refused(toy):
    dynamics.unregister_domain("toy")
    try:
        assert tuple(dynamics.DOMAINS) == ("orbit", "drone")
        with pytest.raises(ConfigError, match=r"key 'domain': must be one of orbit, drone \(got 'toy'\)"):
            load_task(TOY_TASK)
        with pytest.raises(ValueError, match="unknown domain 'toy': valid domains are orbit, drone$"):
            dynamics.get_domain("toy")
    finally:
        dynamics.register_domain("toy", "toy_domain")


def test_registration_by_environment(toy, monkeypatch):
    """``PEWARP_DOMAINS`` registers a domain in a process that cannot call register_domain (the CLI tools)."""
    dynamics.unregister_domain("toy")
    try:
        monkeypatch.setenv("PEWARP_DOMAINS", "toy=toy_domain")
        monkeypatch.setattr(dynamics, "_env_done", False)
        assert "toy" in dynamics.DOMAINS and dynamics.get_rules("toy").NAME == "toy"
        monkeypatch.setenv("PEWARP_DOMAINS", "toy")
        monkeypatch.setattr(dynamics, "_env_done", False)
        with pytest.raises(ValueError, match="expected NAME=PACKAGE"):
            dynamics.domains()
    finally:
        monkeypatch.setattr(dynamics, "_env_done", True)
        dynamics.register_domain("toy", "toy_domain")


# ------------------------------------------------------------------ physics through the engine


def test_one_decision_from_rest_is_the_closed_form(cfg):
    """One decision of constant acceleration from rest moves an agent by a T^2 / 2 in the plane (z held)."""
    from pewarp.engine import Game

    g = Game(cfg, 4, device="cpu", seed=3)
    g.curriculum.set_final()
    pos = torch.tensor([[-20.0, 0.0, 0.0], [-20.0, 6.0, 0.0], [20.0, 10.0, 0.0]]).expand(4, 3, 3).contiguous()
    g.t.pos.copy_(pos)
    g.t.vel.zero_()
    act = torch.tensor([[0.6, 0.0, 0.8], [0.0, -1.0, 0.0], [-0.3, 0.4, 0.0]])  # normalized; z is ignored
    g.t.actions.copy_(act.expand(4, 3, 3))
    g.step()
    assert int(g.t.done.sum()) == 0
    T, a_max = cfg["game"]["decision_interval"], cfg["game"]["pursuer_u_max"]
    a = a_max * act.double().numpy()
    a[:, 2] = 0.0
    want_p = pos.double().numpy() + 0.5 * a[None] * T * T
    np.testing.assert_allclose(g.t.pos.double().numpy(), want_p, atol=1e-5)
    np.testing.assert_allclose(g.t.vel.double().numpy(), np.broadcast_to(a * T, (4, 3, 3)), atol=1e-6)
    # x: 0.5 * 1.2 m/s^2 * 0.25 s^2 = 0.15 m exactly
    np.testing.assert_allclose(g.t.pos[:, 0, 0].double().numpy() + 20.0, 0.15, atol=1e-5)


def test_wall_ends_the_game(cfg):
    """A pursuer flying through the arena's x wall crashes; the evader beyond it loses (keep-in)."""
    from pewarp.engine import Game

    g = Game(cfg, 2, device="cpu", seed=3)
    g.curriculum.set_final()
    pos = torch.tensor([[[49.8, 0.0, 0.0], [-20.0, 6.0, 0.0], [20.0, 10.0, 0.0]],
                        [[-20.0, 0.0, 0.0], [-20.0, 6.0, 0.0], [20.0, -49.8, 0.0]]])
    vel = torch.zeros(2, 3, 3)
    vel[0, 0, 0] = 4.0
    vel[1, 2, 1] = -4.0
    g.t.pos.copy_(pos)
    g.t.vel.copy_(vel)
    g.t.actions.zero_()
    g.step()
    assert g.t.done.tolist() == [1, 1]
    assert g.t.cause.tolist() == [K.P_CRASH, K.KEEPIN]


# ------------------------------------------------------------------ training, evaluation, export


def test_trains_evaluates_and_exports(cfg, run, tmp_path):
    from pewarp import inference as I
    from pewarp.evaluate import evaluate, load_policy
    from pewarp.export import export_run, make_contract
    from pewarp.engine import Game
    from pewarp.rl.vecenv import observation_view
    from _helpers import play_random

    r, run_dir, hist = run
    assert [row["sides"][0] for row in hist] == ["pursuer", "evader"]
    assert r.iterations == {"pursuer": 1, "evader": 1}
    assert os.path.isfile(os.path.join(run_dir, "checkpoint.pt"))

    G = cfg["eval"]["num_games"]
    pursuers = load_policy(run_dir, "pursuer")
    assert pursuers.domain in (None, "toy")
    results = {}
    for name in ("own", "ref:idle", "ref:flee"):
        evader = load_policy(run_dir, "evader") if name == "own" else load_policy(name, "evader", cfg)
        res = evaluate(cfg, pursuers, evader)
        assert res.num_games == G and res.summary["games"] == G and res.summary["unfinished"] == 0
        assert ((res.cause >= K.CAPTURE) & (res.cause < len(K.CAUSES))).all(), res.cause  # every game ended
        assert (res.steps >= 1).all() and (res.steps <= 40).all()
        assert not np.isnan(res.final_dist).any()
        results[name] = res
    # the scripted pure pursuit (ref:guidance) against a still evader: it must catch most of them in the toy
    res = evaluate(cfg, load_policy("ref:guidance", "pursuer", cfg), load_policy("ref:idle", "evader", cfg))
    cap = float((res.cause == K.CAPTURE).mean())
    assert cap >= 0.9, {K.CAUSES[c]: int((res.cause == c).sum()) for c in set(res.cause.tolist())}

    # export, and the contract's observation rebuilt by the NumPy runtime against the engine's
    folders = export_run(run_dir, out=str(tmp_path / "exported"))
    assert set(folders) == {"pursuer", "evader"}
    pol = I.load_policy(str(tmp_path / "exported"), side="pursuer", expect_task="toy_2v1", backend="torchscript")
    assert pol.contract["game"]["domain"] == "toy"
    game = Game(cfg, 8, device="cpu", seed=5)
    game.curriculum.set_final()
    play_random(game, 3, seed=2)
    cur = game.t.curriculum.numpy()
    for side in ("pursuer", "evader"):
        contract = make_contract(cfg, side, game.obs_dim)
        I.check_layout(contract)
        got = I.build_observation(contract, game.t.pos.numpy(), game.t.vel.numpy(), game.t.ref_pos.numpy(),
                                  game.t.step_count.numpy(), float(cur[0]), float(cur[1]))
        want = observation_view(game, side)["policy"].numpy()
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5, err_msg=side)
    obs = observation_view(game, "pursuer")["policy"].numpy()
    acts = pol.act(obs)
    assert acts.shape == (obs.shape[0], 3) and np.isfinite(acts).all()
    with open(os.path.join(folders["pursuer"], "policy.json")) as f:
        assert json.load(f)["game"]["domain"] == "toy"


def test_the_toy_owns_its_section_and_no_shared_file_names_it(cfg):
    """The toy's parameters are its own section (``toy:``), read into its kernel parameters; and the package, the
    tools and every other task file never name it, nor does shared code test a domain's name outside the registry
    and the domain packages: adding the toy touched only tests/toy_domain, tests/toy_2v1.yaml and this test."""
    import re

    from toy_domain import funcs as toy_funcs

    assert cfg["toy"]["speed_max"] == 5.0 and cfg["toy"]["arena_hi"] == [50.0, 50.0, 1.0]
    assert cfg["drone"]["speed_max"] == dynamics.get_rules("drone").CONFIG["speed_max"].default  # untouched
    d = toy_funcs.make_params(cfg)
    assert (d.speed_max, d.speed_max_e, tuple(d.arena_hi)) == (5.0, 4.0, (50.0, 50.0, 1.0))
    repo = os.path.dirname(HERE)
    shared = [os.path.join(dp, f) for top in ("pewarp", "train", "tools", "tasks")
              for dp, _, files in os.walk(os.path.join(repo, top)) for f in files if f.endswith((".py", ".yaml"))]
    assert len(shared) > 40
    by_name = re.compile(r"""(==|!=)\s*["'](orbit|drone)["']|\[["'](orbit|drone)["']\]""")
    for path in shared:
        text = open(path).read()
        assert "toy" not in text.lower(), path
        if os.sep + "dynamics" + os.sep not in path:
            assert not by_name.search(text), f"{path}: tests a domain by name: {by_name.search(text).group(0)}"
