"""The model mismatch of the prediction (pewarp.mismatch) against a float64 recomputation with pewarp.reference
(the CW STM in closed form, RK4 of the nonlinear truth), and its quadratic growth with the offset."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pewarp import evaluate as E
from pewarp import reference as R
from pewarp.config import load_task
from pewarp.game import kernels as K


def f64_samples(res, cfg) -> np.ndarray:
    """Every sample [T, G, n] recomputed in float64 from the recorded states (the same float32 inputs)."""
    P = R.RefParams.from_config(cfg)
    tp = res.mismatch["tp"]
    h0 = cfg["game"]["decision_interval"] / cfg["game"]["substeps"]
    m = int(math.ceil(tp / h0 - 1e-9))
    h = tp / m
    T = res.mismatch["samples"].shape[0]
    G, n = res.num_games, P.n_p
    out = np.full((T, G, n), np.nan)
    for k in range(T):
        for g in range(G):
            if k >= res.steps[g]:
                continue  # the game had ended
            pos = res.traj_pos[k + 1, g].astype(np.float64)
            vel = res.traj_vel[k + 1, g].astype(np.float64)
            re, ve = pos[n], vel[n]
            for _ in range(m):
                re, ve = R.rk4_step(re, ve, np.zeros(3), h, P.n, P.mu, P.a)
            for i in range(n):
                pred, _ = R.cw_propagate(pos[i] - pos[n], vel[i] - vel[n], tp, P.n)
                ri, vi = pos[i], vel[i]
                for _ in range(m):
                    ri, vi = R.rk4_step(ri, vi, np.zeros(3), h, P.n, P.mu, P.a)
                out[k, g, i] = 1000.0 * np.linalg.norm(pred - (ri - re))
    return out


@pytest.mark.parametrize("task,tp", [("orbit_2v1", None), ("orbit_3v1", 1500.0)])
def test_mismatch_equals_a_float64_recomputation(task, tp):
    """Six games of guidance against flee (impulses between decisions, captures ending games at different decisions):
    every sample, its mean and 95th percentile agree with float64 to float32 rounding (a few cm of errors of metres).
    t_p 1500 s is no whole number of decisions (25 substeps of 60 s)."""
    over = [] if tp is None else [f"curriculum.tp=[{tp}, {tp}]"]
    cfg = E.eval_config(load_task(task), over)
    res = E.evaluate(cfg, E.load_policy("ref:guidance", "pursuer", cfg), E.load_policy("ref:flee", "evader", cfg),
                     num_games=6, record=True, mismatch=True)
    assert (res.cause == K.CAPTURE).all() and len(set(res.steps)) > 1
    s = res.mismatch["samples"]
    ref = f64_samples(res, cfg)
    assert np.array_equal(np.isnan(s), np.isnan(ref))
    ok = np.isfinite(ref)
    assert ok.sum() == res.steps.sum() * cfg["game"]["num_pursuers"] == res.mismatch["count"]
    assert ref[ok].min() > 0.5  # metres: the model error is far above the float32 rounding the tolerance allows
    # float32 kernels: the largest difference measured was 0.05 m (orbit_2v1) and 0.08 m (orbit_3v1, 25 substeps) of
    # errors of 1-15 m; a substep more or less, or t_p off by one substep, moves them by about 8%
    np.testing.assert_allclose(s[ok], ref[ok], rtol=0, atol=0.15)
    assert res.summary["mismatch_mean_m"] == pytest.approx(ref[ok].mean(), rel=2e-3)
    assert res.summary["mismatch_p95_m"] == pytest.approx(np.percentile(ref[ok], 95), rel=5e-3)
    per_game = np.nanmean(ref.transpose(1, 0, 2).reshape(6, -1), axis=1)
    np.testing.assert_allclose(res.mismatch["per_game"], per_game, rtol=2e-3)


def test_mismatch_grows_quadratically_with_the_offset():
    """Whole states scaled by s: the error scales by s^2 (log-log slope 2, error / s^2 constant to 2%)."""
    from pewarp.evaluate import mismatch_scaling as scaling_table

    cfg = E.eval_config(load_task("orbit_2v1"))
    rows = scaling_table(cfg, scales=(0.5, 1.0, 2.0), num_games=32)
    assert [r["scale"] for r in rows] == [0.5, 1.0, 2.0]
    for a, b in zip(rows, rows[1:]):
        assert b["offset"] / a["offset"] == pytest.approx(2.0, rel=1e-2)  # measured after the first decision
        assert b["slope"] == pytest.approx(2.0, abs=0.03)
    ratio = [r["per_s2"] for r in rows]
    assert max(ratio) / min(ratio) < 1.02


def test_drone_prediction_is_exact_without_control_and_the_option_is_off_by_default():
    cfg = E.eval_config(load_task("drone_2v1"))
    res = E.evaluate(cfg, E.load_policy("ref:guidance", "pursuer", cfg), E.load_policy("ref:flee", "evader", cfg),
                     num_games=8, mismatch=True)
    assert res.mismatch["count"] > 0 and res.summary["mismatch_p95_m"] < 1e-3  # float32 rounding of metres
    plain = E.evaluate(cfg, E.load_policy("ref:guidance", "pursuer", cfg), E.load_policy("ref:flee", "evader", cfg),
                       num_games=8)
    assert plain.mismatch is None and "mismatch_mean_m" not in plain.summary
    assert np.array_equal(plain.cause, res.cause)
