"""The obstacles' radius curriculum (curriculum.obstacle_radius): each game starts with every drawn radius
scaled by the current fraction, moved by the run's iterations or by games ended, and the evaluation plays
at the final fraction."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp

from pewarp import evaluate as E
from pewarp.config import ConfigError, load_task
from pewarp.engine import Game
from pewarp.opponents import make_reference

DEVICES = ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])
R_MIN, R_MAX = 4.0, 8.0  # drone_2v1_obstacles' obstacles.radius [m]


def radii(game: Game) -> np.ndarray:
    r = game.obstacles.numpy()[..., 3]
    return r[r > 0.0]


@pytest.mark.parametrize("device", DEVICES)
def test_radius_follows_the_progress_by_iterations(device):
    cfg = load_task("drone_2v1_obstacles", ["curriculum.obstacle_radius=[0.25, 1.0]", "curriculum.by=iterations"])
    assert cfg["obstacles"]["radius"] == [R_MIN, R_MAX]
    game = Game(cfg, 64, device, seed=3)
    for prog, f in ((0.0, 0.25), (0.5, 0.625), (1.0, 1.0)):
        game.curriculum.set_progress(prog)
        game.reset()
        r = radii(game)
        assert r.size > 64 * 4  # most of the 6 spheres per game were placed
        assert r.min() >= f * R_MIN - 1e-4 and r.max() <= f * R_MAX + 1e-4, (prog, r.min(), r.max())
        assert r.max() > f * (R_MIN + 0.9 * (R_MAX - R_MIN))  # the whole scaled range is drawn, not a point
    # games restarted inside a step take the fraction of that moment too
    game.curriculum.set_progress(0.0)
    game.actions.zero_()
    while True:
        game.step()
        if game.done.numpy().any():
            break
    ended = np.nonzero(game.done.numpy())[0]
    r = game.obstacles.numpy()[ended, :, 3]
    assert r[r > 0].max() <= 0.25 * R_MAX + 1e-4


def test_radius_by_games_and_evaluation_at_the_final_fraction():
    cfg = load_task("drone_2v1_obstacles", ["curriculum.obstacle_radius=[0.5, 1.0]", "curriculum.by=games"])
    game = Game(cfg, 32, "cpu", seed=1)
    game.curriculum.launch()  # no game has ended: progress 0
    game.reset()
    assert radii(game).max() <= 0.5 * R_MAX + 1e-4
    game.curriculum.set_final()
    game.reset()
    r = radii(game)
    assert r.min() >= R_MIN - 1e-4 and r.max() > 0.5 * R_MAX + 1e-3
    seen = {}
    ecfg = E.eval_config(cfg)
    E.evaluate(ecfg, make_reference("idle", "pursuer", ecfg), make_reference("idle", "evader", ecfg), num_games=16,
               device="cpu", max_steps=1,
               setup=lambda g: seen.update(r=radii(g)))
    assert seen["r"].min() >= R_MIN - 1e-4  # a run's evaluation plays among full-size spheres

def test_default_is_the_full_radius_and_bad_values_are_refused():
    cfg = load_task("drone_2v1")
    assert cfg["curriculum"]["obstacle_radius"] == [1.0, 1.0]
    for bad in ("[0.0, 1.0]", "[0.5, 1.5]"):
        with pytest.raises(ConfigError, match="obstacle_radius"):
            load_task("drone_2v1_obstacles", [f"curriculum.obstacle_radius={bad}"])
