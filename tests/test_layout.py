"""The observation layout table (``pewarp.game.layout``) against the kernel that writes it by hand (``obs_value``).

For every task, the engine's observations after a few random steps equal, column by column, those the table's
NumPy builder (``pewarp.inference.build_observation``) makes of the same state, and the critic's extra columns
equal their raw quantities over the table's scales; the table's widths are the kernel buffers'; its column names
are unique; and the module imports neither Warp nor torch.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch
import warp as wp

from pewarp import export as E
from pewarp import inference as I
from pewarp.config import load_task
from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.game import layout
from pewarp.rl.vecenv import SIDES, observation_view

from _helpers import play_random

TASKS = ["orbit_2v1", "orbit_3v1", "drone_2v1", "drone_2v1_obstacles"]
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RTOL = ATOL = 1e-5  # float32: the kernel's and NumPy's rounding (as tests/test_export.py)


def play(game: Game, steps: int, seed: int) -> None:
    """Random actions (some games end and restart); in the drone, half the evaders then slower than
    axis_min_speed, so that the cone axis falls back to the fixed one."""
    gen = play_random(game, steps, seed)
    G, n = game.num_games, game.num_pursuers
    if game.cfg["domain"] == "drone":
        slow = torch.randn(G // 2, 3, generator=gen)
        wp.synchronize_device(game.device)
        game.t.vel[::2, n] = (0.3 * slow / slow.norm(dim=1, keepdim=True)).to(game.t.vel.device)
        game.t.actions.zero_()
        game.step()
    wp.synchronize_device(game.device)


def assert_columns_close(got: np.ndarray, want: np.ndarray, names: list[str], what: str) -> None:
    """Every column equal within float32 tolerance; the failure names each column that is not."""
    assert got.shape == want.shape, f"{what}: shape {got.shape}, the kernel's {want.shape}"
    err = np.abs(got.astype(np.float64) - want.astype(np.float64))
    ok = err <= ATOL + RTOL * np.abs(want.astype(np.float64))
    bad = [f"column {j} {names[j]} (max |diff| {np.nanmax(err[:, j]) if np.isfinite(err[:, j]).any() else 'nan'})"
           for j in range(want.shape[1]) if not ok[:, j].all()]
    assert not bad, f"{what}: the kernel's observations differ from the table's at " + ", ".join(bad)


@pytest.mark.parametrize("task", TASKS)
def test_kernel_observations_match_the_table(task, device):
    cfg = load_task(task)
    game = Game(cfg, 64, device, seed=3)
    lay = layout.for_config(cfg)
    dp, extra, dc = lay.dims
    n, G = game.num_pursuers, game.num_games
    # the table's widths are the kernel buffers'
    assert (game.obs_dim, game.critic_dim) == (dp, dc) and extra == dc - dp
    assert K.obs_dims_of(cfg) == lay.dims
    assert game.obs_p.shape == (G * n, dp) and game.critic_p.shape == (G * n, dc)
    assert game.obs_e.shape == (G, dp) and game.critic_e.shape == (G, dc)
    play(game, 5, seed=2)
    cur = game.curriculum.values.numpy()
    pos, vel, ref_pos = game.pos.numpy(), game.vel.numpy(), game.ref_pos.numpy()
    step = game.step_count.numpy()
    obstacles = game.obstacles.numpy() if cfg["obstacles"]["count"] else None
    gs = E.game_section(cfg)
    for side in SIDES:
        cols = lay.columns(side, gs, critic=True)
        names = [c["name"] for c in cols]
        assert len(cols) == dc and [c["index"] for c in cols] == list(range(dc))
        assert cols[:dp] == I.observation_layout(side, gs)
        view = observation_view(game, side)
        want, critic = view["policy"].cpu().numpy(), view["critic"].cpu().numpy()
        contract = E.make_contract(cfg, side, game.obs_dim)
        got = I.build_observation(contract, pos, vel, ref_pos, step, float(cur[0]), float(cur[1]), obstacles)
        assert_columns_close(got, want, names, f"{task} {side} policy")
        # the critic row: the policy row, then the critic's blocks, each raw quantity over the table's scale
        np.testing.assert_array_equal(critic[:, :dp], want, err_msg=f"{task} {side}: critic row != policy row")
        rows = len(lay.row_agents(side))  # rows per game
        raw = {"evader_pos": np.repeat(pos[:, n], rows, axis=0), "prediction_horizon": np.full((G * rows, 1), cur[2])}
        assert [b.key for b in lay.critic_blocks] == list(raw), "a critic block this test does not know"
        built = np.concatenate([raw[b.key] for b in lay.critic_blocks], axis=1)
        scale = np.array([c["scale"] for c in cols[dp:]])
        assert_columns_close(built / scale, critic[:, dp:], names[dp:], f"{task} {side} critic")


@pytest.mark.parametrize("task", TASKS)
def test_column_names_are_unique(task):
    cfg = load_task(task)
    gs = E.game_section(cfg)
    lay = layout.for_config(cfg)
    for side in SIDES:
        for critic in (False, True):
            names = lay.names(side, critic=critic)
            assert names == [c["name"] for c in lay.columns(side, gs, critic=critic)]
            dup = sorted({x for x in names if names.count(x) > 1})
            assert not dup, f"{task} {side}: repeated column names {dup}"


@pytest.mark.parametrize("n", [1, 2, 3, 5])
@pytest.mark.parametrize("num_obstacles", [0, 4])
@pytest.mark.parametrize("bounded", [False, True])
def test_blocks_tile_the_row(n, num_obstacles, bounded):
    """Every size: the blocks cover the critic row without gaps, the policy row is its non-critic part, the
    slots come first and each side's names are unique."""
    lay = layout.for_sizes(n, num_obstacles, bounded)
    c = 0
    for s in lay.spans:
        assert s.start == c
        c = s.stop
    assert c == lay.critic_dim == K.obs_dims(n, num_obstacles, bounded)[2]
    assert lay.policy_dim == sum(s.width for s in lay.spans if not s.block.critic)
    per = len(lay.per_pursuer) * n
    assert lay.slots == slice(0, n * lay.slot_width) == slice(0, lay.spans[per].start)
    assert all(s.slot == k // len(lay.per_pursuer) for k, s in enumerate(lay.spans[:per]))
    assert lay.has("own_offset") == bounded and lay.has("obstacle_dist") == (num_obstacles > 0)
    for side in SIDES:
        names = lay.names(side, critic=True)
        assert len(names) == len(set(names)) == lay.critic_dim
    # a pursuer's row: itself first, then the others in cyclic order; the evader's: pursuers 0..n-1
    assert lay.slot_agents("pursuer") == tuple(tuple((i + k) % n for k in range(n)) for i in range(n))
    assert lay.slot_agents("evader") == (tuple(range(n)),)
    assert lay.row_agents("pursuer") == tuple(range(n)) and lay.row_agents("evader") == (n,)


@pytest.mark.parametrize("n", [1, 2, 3])
@pytest.mark.parametrize("num_obstacles", [0, 4])
@pytest.mark.parametrize("bounded", [False, True])
def test_kernel_offsets_are_the_tables(n, num_obstacles, bounded):
    """The column offsets obs_value is compiled with (``kernels``' constants from ``slot_offset``/``shared_offset``)
    are where the placed layout puts each block, and the kernel writes the blocks in the table's order."""
    lay = layout.for_sizes(n, num_obstacles, bounded)
    assert tuple(b.key for b in layout.TABLE) == K.OBS_ORDER
    assert K.SLOT == lay.slot_width
    for k in range(n):
        assert lay.start("rel_vel", k) == k * K.SLOT + K.SLOT_VEL and lay.start("rel_pos", k) == k * K.SLOT
    base = n * K.SLOT
    for key, const in (("keepin_offset", K.AT_KEEPIN), ("evader_vel", K.AT_EVADER_VEL), ("time_left", K.AT_TIME_LEFT),
                       ("cone_L", K.AT_CONE_L), ("cone_theta", K.AT_CONE_THETA), ("cone_axis", K.AT_CONE_AXIS)):
        assert lay.start(key) == base + const, key
    after = [s.start for s in lay.spans if s.block.when or s.block.critic]
    assert after[0] == base + K.AT_SHARED_END


def test_layout_imports_neither_warp_nor_torch():
    code = ("import sys, pewarp.game.layout, pewarp.inference; "
            "print(sorted(m for m in ('warp', 'torch') if m in sys.modules))")
    env = {**os.environ, "PYTHONPATH": REPO, "OMP_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
