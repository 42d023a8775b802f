"""The charging evader (``ref:charge``, a drone pursuer anchor): its command against hand-worked states, and what it
does through the engine behind the pursuers' safety filter."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _helpers import assign, host

from pewarp import evaluate as E
from pewarp import opponents as O
from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.rl.vecenv import observation_view


@pytest.fixture(scope="module")
def cfg():
    return load_task("drone_2v1")


def command_at(cfg, device, pursuers, evader, **params) -> np.ndarray:
    """ref:charge's command (float64) in one game with the drones at rest at the given positions (m)."""
    game = Game(cfg, 1, device=device, seed=0)
    game.curriculum.set_final()
    game.reset(0)
    pos = np.array(pursuers + [evader], dtype=np.float64)[None]
    assign(game.t.pos, pos)
    assign(game.t.vel, np.zeros_like(pos))
    game.refresh_observations()
    act = O.reference_from_spec("ref:charge" + (f"({','.join(f'{k}={v}' for k, v in params.items())})"
                                                 if params else ""), "evader", cfg)
    return host(act(observation_view(game, "evader")))[0]


def test_it_flies_at_the_nearest_pursuer(cfg, device):
    """Far from both pursuers and at rest in mid-arena it commands full thrust at the nearer one (the velocity error
    5 m/s over 0.4 s is 12.5 m/s^2, clipped to the 5 m/s^2 authority)."""
    near, far = [30.0, 20.0, 25.0], [-40.0, 0.0, 25.0]
    here = [0.0, 0.0, 25.0]
    a = command_at(cfg, device, [far, near], here)
    want = (np.array(near) - here) / np.linalg.norm(np.array(near) - here)
    np.testing.assert_allclose(a, want, atol=1e-5)
    slow = command_at(cfg, device, [far, near], here, speed=1.0)  # 1 m/s / 0.4 s / 5 m/s^2 = 0.5
    np.testing.assert_allclose(slow, 0.5 * want, atol=1e-5)


def test_it_stands_off_and_slides(cfg, device):
    """1.5 m outside the pursuer's 2 m safety sphere and at rest: it may close at sqrt(2 * 0.8 * 5 * (1.5 - 1)) = 2 m/s
    (the 3 m standoff is 1 m outside the sphere), and the other 3 m/s of its 5 m/s go sideways; the command is that
    velocity error over 0.4 s, clipped to unit norm: 2 / sqrt(13) of it towards the pursuer."""
    a = command_at(cfg, device, [[3.5, 0.0, 25.0], [-60.0, 0.0, 25.0]], [0.0, 0.0, 25.0])
    assert np.linalg.norm(a) == pytest.approx(1.0, abs=1e-5)
    assert a[0] == pytest.approx(2.0 / math.sqrt(13.0), abs=1e-5)
    inside = command_at(cfg, device, [[2.5, 0.0, 25.0], [-60.0, 0.0, 25.0]], [0.0, 0.0, 25.0])
    assert inside[0] == pytest.approx(0.0, abs=1e-6)  # inside its standoff it closes no more, all sideways


def test_it_keeps_inside_the_arena(cfg, device):
    """A pursuer low over the ground: the evader 6 m above the ground aims down at it, and the keep-in (below the
    zone's half-height margin, a predicted offset past 0.5) pulls it up instead."""
    a = command_at(cfg, device, [[0.0, 0.0, 1.0], [-60.0, 0.0, 25.0]], [30.0, 0.0, 6.0])
    assert a[2] > 0.0


def test_through_the_engine(cfg):
    """Against still pursuers behind the filter: no collision, no exit, never inside the 2 m safety sphere of a
    pursuer (the standoff's 1 m, less the braking's lag); pure pursuit (ref:guidance) catches it every time."""
    still = E.evaluate(cfg, O.idle(cfg), O.make_reference("charge", "evader", cfg), num_games=64, record=True)
    s = still.summary
    assert s["rate_collision"] == 0.0 and s["rate_keepin"] == 0.0 and s["rate_evader_crash"] == 0.0
    tp, n = still.traj_pos, cfg["game"]["num_pursuers"]  # [T+1, G, agents, 3], the evader last
    gap = np.linalg.norm(tp[:, :, :n] - tp[:, :, n:], axis=-1).min(axis=-1)
    assert np.nanmin(gap) > cfg["game"]["d_safe_pe"]
    chased = E.evaluate(cfg, O.make_reference("guidance", "pursuer", cfg), O.make_reference("charge", "evader", cfg),
                        num_games=64).summary
    assert chased["rate_capture"] == 1.0


def test_bad_parameters_are_named(cfg):
    with pytest.raises(ValueError, match="standoff"):
        O.reference_from_spec("ref:charge(standoff=1.5)", "evader", cfg)
    with pytest.raises(ValueError, match="speed"):
        O.reference_from_spec("ref:charge(speed=0)", "evader", cfg)
    with pytest.raises(ValueError, match="plays the evader"):
        O.reference_from_spec("ref:charge", "pursuer", cfg)
    with pytest.raises(ValueError, match="orbit"):
        O.make_reference("charge", "evader", load_task("orbit_2v1"))
