"""Orbital dynamics: the CW state transition matrix and the nonlinear truth model.

The float64 reference (``pewarp.reference``) is checked against independent forms (the matrix
exponential, the group property, ``scipy.integrate.solve_ivp``); the in-kernel float32 Warp
functions (``pewarp.dynamics.orbit``) are checked against the reference through small test kernels.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import warp as wp
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from pewarp import reference as R
from pewarp.dynamics.orbit import funcs as O

N_MOTION = R.mean_motion()
T_ORBIT = 2.0 * math.pi / N_MOTION  # [s], about 86164 s at GEO
# nondimensional state (r, v / n): the STM's blocks then share one scale, so one relative norm fits all
D = np.diag([1.0, 1.0, 1.0, 1.0 / N_MOTION, 1.0 / N_MOTION, 1.0 / N_MOTION])
D_INV = np.linalg.inv(D)


def nondim(Phi: np.ndarray) -> np.ndarray:
    return D @ Phi @ D_INV


def rel_err(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / np.linalg.norm(b))


# ----------------------------------------------------------------------------- float64 STM


@pytest.mark.parametrize("t", [0.0, 1.0, 60.0, 600.0, 1200.0, 5000.0,
                               0.5 * T_ORBIT, T_ORBIT, 2.3 * T_ORBIT, 3.0 * T_ORBIT])
def test_stm_matches_matrix_exponential(t):
    A = R.cw_matrix(N_MOTION)
    Phi = R.cw_stm(t, N_MOTION)
    E = expm(A * t)
    assert rel_err(nondim(Phi), nondim(E)) < 1e-10
    # the dominant blocks (those that are not near zero at whole orbits) also one by one
    for rows, cols in ((slice(0, 3), slice(0, 3)), (slice(0, 3), slice(3, 6)), (slice(3, 6), slice(3, 6))):
        if t > 0:
            assert rel_err(Phi[rows, cols], E[rows, cols]) < 1e-10


def test_stm_group_property_and_determinant(rng):
    for _ in range(20):
        a, b = rng.uniform(-1.5 * T_ORBIT, 1.5 * T_ORBIT, size=2)
        lhs = R.cw_stm(a, N_MOTION) @ R.cw_stm(b, N_MOTION)
        assert rel_err(nondim(lhs), nondim(R.cw_stm(a + b, N_MOTION))) < 1e-10
        assert abs(np.linalg.det(R.cw_stm(a, N_MOTION)) - 1.0) < 1e-9
    assert np.array_equal(R.cw_stm(0.0, N_MOTION), np.eye(6))


def test_cw_accel_is_the_system_matrix(rng):
    A = R.cw_matrix(N_MOTION)
    x = np.concatenate([rng.normal(0, 100, 3), rng.normal(0, 0.01, 3)])
    np.testing.assert_allclose(R.cw_accel(x[:3], x[3:], N_MOTION), (A @ x)[3:], rtol=1e-14)
    # the closed relative orbit y' = -2n x, x' = z' = 0 comes back after one orbit
    r0 = np.array([30.0, -20.0, 10.0])
    r1, v1 = R.cw_propagate(r0, [0.0, -2 * N_MOTION * r0[0], 0.0], T_ORBIT, N_MOTION)
    np.testing.assert_allclose(r1, r0, atol=1e-9)


# ----------------------------------------------------------------------------- in-kernel (float32) functions


@wp.kernel
def _stm_kernel(r: wp.array(dtype=wp.vec3), v: wp.array(dtype=wp.vec3), t: wp.array(dtype=float), n: float,
                mu: float, a: float, r_out: wp.array(dtype=wp.vec3), v_out: wp.array(dtype=wp.vec3),
                acc_cw: wp.array(dtype=wp.vec3), acc_nl: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    r1, v1 = O.cw_stm_apply(r[i], v[i], t[i], n)
    r_out[i] = r1
    v_out[i] = v1
    acc_cw[i] = O.cw_accel(r[i], v[i], n)
    acc_nl[i] = O.nonlinear_accel(r[i], v[i], n, mu, a)


@wp.kernel
def _rk4_kernel(r0: wp.array(dtype=wp.vec3), v0: wp.array(dtype=wp.vec3), num_steps: int, h: float, n: float,
                mu: float, a: float, r_out: wp.array(dtype=wp.vec3), v_out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    r = r0[i]
    v = v0[i]
    for _k in range(num_steps):
        r, v = O.rk4_step(r, v, wp.vec3(0.0), h, n, mu, a)
    r_out[i] = r
    v_out[i] = v


# small t, the decision interval and horizons, both sides of the series branch at nt = 0.5, half and one orbit
STM_TIMES = [0.0, 0.5, 1.0, 10.0, 60.0, 600.0, 1200.0, 3600.0, 6700.0, 7000.0, 0.5 * T_ORBIT, T_ORBIT]


def test_kernel_stm_matches_float64(device, rng):
    m = 16  # random relative states per time
    times = np.repeat(STM_TIMES, m)
    k = len(times)
    r = rng.normal(0.0, 100.0, (k, 3)).astype(np.float32)  # [km]
    v = rng.normal(0.0, 0.01, (k, 3)).astype(np.float32)  # [km/s]
    outs = [wp.zeros(k, dtype=wp.vec3, device=device) for _ in range(4)]
    inputs = [wp.array(r, dtype=wp.vec3, device=device), wp.array(v, dtype=wp.vec3, device=device),
              wp.array(times.astype(np.float32), dtype=float, device=device), N_MOTION, R.MU, R.A_GEO]
    wp.launch(_stm_kernel, k, inputs=inputs, outputs=outs, device=device)
    r_k, v_k, acw_k, anl_k = (o.numpy().astype(np.float64) for o in outs)
    for i in range(k):
        r_ref, v_ref = R.cw_propagate(r[i], v[i], float(np.float32(times[i])), N_MOTION)
        assert rel_err(r_k[i], r_ref) < 1e-5, (times[i], r_k[i], r_ref)
        assert rel_err(v_k[i], v_ref) < 1e-5, (times[i], v_k[i], v_ref)
        assert rel_err(acw_k[i], R.cw_accel(r[i], v[i], N_MOTION)) < 1e-5
        assert rel_err(anl_k[i], R.nonlinear_accel(r[i], v[i], N_MOTION)) < 1e-5


def _states_at(sep: float, rng: np.random.Generator, m: int):
    """m relative states at distance sep [km]: closed CW orbits, every other one kicked by ~1 m/s."""
    d = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r0 = d * sep
    v0 = np.stack([np.zeros(m), -2.0 * N_MOTION * r0[:, 0], np.zeros(m)], axis=1)
    v0[1::2] += rng.normal(0.0, 1e-3, (m // 2, 3)) * sep / 100.0
    return r0, v0


def _kernel_propagate(r0, v0, num_steps, h, device):
    r0 = np.asarray(r0, np.float32)
    v0 = np.asarray(v0, np.float32)
    m = len(r0)
    ro, vo = wp.zeros(m, dtype=wp.vec3, device=device), wp.zeros(m, dtype=wp.vec3, device=device)
    inputs = [wp.array(r0, dtype=wp.vec3, device=device), wp.array(v0, dtype=wp.vec3, device=device),
              num_steps, h, N_MOTION, R.MU, R.A_GEO]
    wp.launch(_rk4_kernel, m, inputs=inputs, outputs=[ro, vo], device=device)
    return ro.numpy().astype(np.float64), vo.numpy().astype(np.float64)


def _truth(r0, v0, t_end):
    y0 = np.concatenate([r0, v0]).astype(np.float64)
    sol = solve_ivp(R.nonlinear_rhs, (0.0, t_end), y0, method="DOP853", rtol=1e-12, atol=1e-14, args=(N_MOTION,))
    assert sol.success
    return sol.y[:3, -1], sol.y[3:, -1]


H = 60.0  # [s] the game's RK4 substep
N_STEPS = int(round(T_ORBIT / H))  # one orbit


def test_kernel_rk4_matches_solve_ivp_over_one_orbit(device, rng):
    r0, v0 = _states_at(100.0, rng, 8)
    r0, v0 = r0.astype(np.float32).astype(np.float64), v0.astype(np.float32).astype(np.float64)
    r_k, v_k = _kernel_propagate(r0, v0, N_STEPS, H, device)
    for i in range(len(r0)):
        r_t, v_t = _truth(r0[i], v0[i], N_STEPS * H)
        err = np.linalg.norm(r_k[i] - r_t)
        assert err < 0.005, f"state {i}: position error {err * 1e3:.2f} m"  # [km]
        assert np.linalg.norm(v_k[i] - v_t) < 1e-6  # [km/s], 1 mm/s
        # the float64 reference RK4 is the same scheme: it must be much closer still
        r, v = r0[i], v0[i]
        for _ in range(N_STEPS):
            r, v = R.rk4_step(r, v, np.zeros(3), H, N_MOTION)
        assert np.linalg.norm(r - r_t) < 1e-6


def test_nonlinear_minus_cw_gap_is_quadratic_in_separation(device, rng):
    """Truth minus CW after one orbit, for the same states at 10 km and scaled to 100 km."""
    r_small, v_small = _states_at(10.0, rng, 4)
    r_small, v_small = r_small.astype(np.float32).astype(np.float64), v_small.astype(np.float32).astype(np.float64)
    t_end = N_STEPS * H
    gaps_k, gaps_64 = {}, {}
    for scale in (1.0, 10.0):
        r0, v0 = scale * r_small, scale * v_small  # same shape, 10x the size (exact in float32)
        r_k, _ = _kernel_propagate(r0, v0, N_STEPS, H, device)
        cw = [R.cw_propagate(r0[i], v0[i], t_end, N_MOTION)[0] for i in range(len(r0))]
        gaps_k[scale] = np.array([np.linalg.norm(r_k[i] - cw[i]) for i in range(len(r0))])
        gaps_64[scale] = np.array([np.linalg.norm(_truth(r0[i], v0[i], t_end)[0] - cw[i]) for i in range(len(r0))])
        # the kernel's gap is the float64 one, to its float32 propagation error
        np.testing.assert_allclose(gaps_k[scale], gaps_64[scale], rtol=0.02, atol=0.005)
    assert np.all(gaps_64[1.0] > 0.002)  # [km] the model mismatch is real (metres at 10 km, km at 100 km)
    for gaps in (gaps_64, gaps_k):
        ratio = gaps[10.0] / gaps[1.0]
        assert np.all((ratio >= 80.0) & (ratio <= 120.0)), ratio
