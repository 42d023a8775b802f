"""The drone's slow-evader cone (drone.tail_speed, ``funcs.cone_half_angle``): a float64 NumPy statement of which
still pursuers a slow evader's cone captures, against the kernel's capture, and the same states without the rule.
Parametrized over the Warp devices present."""

from __future__ import annotations

import numpy as np
import pytest
import warp as wp
from _helpers import assign, host

from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.game import codes as K

wp.init()
DEVICES = ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])


def captured_ref(pos, vel, cfg) -> np.ndarray:
    """Per game, whether the first pursuer (still) is inside the cone after one of the decision's substeps: the
    evader flies on at its velocity (no command, below its speed limit); the cone's half-angle is theta + (pi -
    theta)(1 - s / tail_speed) below tail_speed, its axis minus the velocity (game.cone_axis below axis_min_speed)."""
    g, d = cfg["game"], cfg["drone"]
    L, th = cfg["curriculum"]["L"][1], np.radians(cfg["curriculum"]["theta"][1])
    h = g["decision_interval"] / g["substeps"]
    out = np.zeros(len(pos), bool)
    for k in range(len(pos)):
        v = vel[k, 2]
        s = np.linalg.norm(v)
        axis = np.asarray(g["cone_axis"], float) if s < d["axis_min_speed"] else -v / s
        half = th + (np.pi - th) * (1.0 - s / d["tail_speed"]) if s < d["tail_speed"] else th
        for step in range(1, g["substeps"] + 1):
            r = pos[k, 0] - (pos[k, 2] + v * h * step)
            dist = np.linalg.norm(r)
            ang = np.arccos(np.clip(np.dot(r, axis) / dist, -1.0, 1.0))
            out[k] |= g["d_safe_pe"] <= dist <= L and ang <= half
    return out


@pytest.mark.parametrize("device", DEVICES)
def test_slow_evader_cone_matches_the_rule(device):
    """Evaders at 0-4 m/s, a still pursuer 2.5-4.8 m off in any direction, the other far away: capture as the float64
    rule says, and with tail_speed 0 only inside the 45 degree tail cone."""
    G = 256
    rng = np.random.default_rng(11)
    pos = np.zeros((G, 3, 3))
    pos[:, 2] = [0.0, 0.0, 25.0]
    w = rng.normal(size=(G, 3))
    pos[:, 0] = pos[:, 2] + w / np.linalg.norm(w, axis=1, keepdims=True) * rng.uniform(2.5, 4.8, (G, 1))
    pos[:, 1] = [-150.0, 150.0, 40.0]
    vel = np.zeros((G, 3, 3))
    u = rng.normal(size=(G, 3))
    vel[:, 2] = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(0.0, 4.0, (G, 1))
    pos, vel = (x.astype(np.float32).astype(np.float64) for x in (pos, vel))
    got, want = {}, {}
    for speed in (2.5, 0.0):
        cfg = load_task("drone_2v1", [f"drone.tail_speed={speed}", "game.safety_filter=false"])
        game = Game(cfg, G, device=device, seed=2)
        game.curriculum.set_final()
        for view, x in ((game.t.pos, pos), (game.t.vel, vel), (game.t.actions, np.zeros_like(pos))):
            assign(view, x)
        game.refresh_observations()
        game.step()
        got[speed] = (host(game.t.done) != 0) & (host(game.t.cause) == K.CAPTURE)
        want[speed] = captured_ref(pos, vel, cfg)
    # exact: float32 and float64 could disagree only on the cone's boundary, and no state of this seed lies there
    np.testing.assert_array_equal(got[2.5], want[2.5])
    np.testing.assert_array_equal(got[0.0], want[0.0])
    assert want[2.5].sum() > want[0.0].sum() + G // 8  # the widening does capture more
    assert not (got[0.0] & ~got[2.5]).any()  # and never less
