"""Speed measurements of the batched games behind ``train/bench.py``: engine game-steps/s (plain launches and
CUDA graph replay), the plain-torch orbital step, analytic FLOP and bytes per game-step against the device's
measured rates, self-play training throughput split by stage, and cold/warm compile times."""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
import tempfile
import time

import torch
import warp as wp

from pewarp.engine import Game
from pewarp.game import kernels as K
from pewarp.game.spec import fuel_spared

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
"""The repository root, put on the compile benchmark's sys.path."""
GPU_SIZES = [1 << 10, 1 << 12, 1 << 14, 1 << 16, 1 << 18, 1 << 20]
CPU_SIZES = [1024, 4096, 16384]


# ----------------------------------------------------------------------------- timing helpers
def sync(device: str) -> None:
    wp.synchronize_device(device)
    if device.startswith("cuda"):
        torch.cuda.synchronize()


def timed(fn, device: str, steps: int, warmup: int = 2) -> float:
    """Seconds per call of fn, after warm-up, with the device synchronized around the timed loop."""
    for _ in range(warmup):
        fn()
    sync(device)
    t0 = time.perf_counter()
    for _ in range(steps):
        fn()
    sync(device)
    return (time.perf_counter() - t0) / steps


# ----------------------------------------------------------------------------- analytic counts
def flops_per_game_step(cfg: dict) -> dict:
    """Floating-point operations of one game-step of the orbit step kernel, counted from the source.

    Convention: +, -, *, / and each of sqrt, sin, cos, exp, atan2, pow count as one operation (the
    transcendental ones run on the special-function units on a GPU, so this is a lower bound of the
    issue slots); comparisons, selects and integer work are not counted. Per-kernel work that the
    compiler can hoist out of the per-game thread (h = T_d / substeps, 0.5 h, h / 6, n^2) is counted
    where it is written, which over-counts by a few operations per step.
    """
    n = cfg["game"]["num_pursuers"]
    A = n + 1  # agents: n pursuers + the evader
    S = cfg["game"]["substeps"]
    # nonlinear_accel (orbit.py): q = (2x + r.r/a)/a: dot 5, /a 1, 2x 1, + 1, /a 1 -> 9; 1+q 1; sqrt 1;
    # f = q(3+3q+q^2)/(1+opq*sq): 3q 1, q*q 1, two adds 2, *q 1, opq*sq 1, +1 1, / 1 -> 8;
    # rd3 = a*a*a*opq*sq 4; k = -mu/rd3 2 (negate + divide); dg: (x - f a) 2, three k* 3 -> 5;
    # result: x: 2n*vy 2, n*n*x 2, two adds 2 -> 6; y: the same 6; z: 0 -> 12.  Sum 42.
    accel = 9 + 1 + 1 + 8 + 4 + 2 + 5 + 12
    # rk4_step: 4 accelerations each + w (3 adds); r2, v2, r3, v3: scalar 0.5h 1 + 3 mul + 3 add = 7 each;
    # r4, v4: 3 mul + 3 add = 6 each; rn and vn: h/6 1, two 2* (6), three adds (9), scale 3, add 3 = 22 each.
    rk4 = 4 * (accel + 3) + 4 * 7 + 2 * 6 + 2 * 22
    # constraints per substep: |ri - re| for n pursuers and |ri - rj| for n(n-1)/2 pairs: sub 3 + dot 5
    # + sqrt 1 = 9 each; keep-in: offset sub 3, /l 3, length_sq 5 -> 11.
    constraints = 9 * n + 9 * n * (n - 1) // 2 + 11
    # propagation: every agent and the ghost (reference) evader, every substep
    propagate = S * ((A + 1) * rk4 + constraints)
    # actions per agent: u*u_max 3; clip_norm: length 6, u_max/m 1, scale 3 -> 10; begin_decision 3;
    # effort: length 6, *u_to_si 1, add 1 -> 8; efficiency -beta m m 3; reward weighting 1 -> 28.
    actions = A * 28
    # per pursuer: r_tp, v_tp 6; capture test: length 6, angle (cross 9, length 6, dot 5, atan2 1) 21;
    # CW prediction (position rows only; the velocity rows are dead code the compiler drops): nt 1,
    # cos, sin 2, 1-cos 4, sin-x series 12, inv_n 1, rx 11, ry 14, rz 4 -> 49; shaped reward: length 6,
    # angle 21, -L /L max 2, -theta /theta 2, two k e^2 + exp 8, weights 3 -> 42; terminal error:
    # length 6, angle 21, 8 -> 35; best-of 3 -> 6 + 27 + 49 + 42 + 35 + 3 = 162.
    per_pursuer = 6 + 6 + 21 + 49 + 42 + 35 + 3
    # rewards of all agents: weights and sums ~ 6 each; the team terminal reward ~ 4.
    rewards = 6 * A + 4
    # observations: relative states (sub + scale = 2 per component): evader row 12 n, pursuer rows 12 n^2;
    # the shared tail: keep-in offset 6, evader velocity 3, time left 2, L 1 per row; critic re 3 + tp 2.
    obs = 12 * n + 12 * n * n + (6 + 3 + 2 + 1 + 5) * A
    total = propagate + actions + n * per_pursuer + rewards + obs
    return {"total": total, "propagation": propagate, "accel_eval": accel, "rk4_per_body": rk4,
            "bodies": A + 1, "substeps": S, "actions": actions, "cone_rewards": n * per_pursuer + rewards,
            "observations": obs}


def bytes_per_game_step(cfg: dict) -> dict:
    """Global-memory bytes one game-step must move at least (every buffer read and written once).

    Per-agent state stays in registers across the substeps (written back once), parameters and the
    curriculum values are broadcast (cached), and the game-end branch (final state, reset, atomics) is
    rare and not counted. float32 and int32 are 4 bytes, vec3 12 bytes.
    """
    n = cfg["game"]["num_pursuers"]
    A = n + 1
    charge = 1 if cfg["rewards"]["failure_charge"] else 0
    credit = 1 if fuel_spared(cfg) == 2 else 0
    dp, _, dc = K.obs_dims_of(cfg)
    read = (A * 12  # actions
            + 4  # rng state
            + A * 24  # pos, vel
            + 24  # ghost pos, vel
            + 4  # step_count
            + A * 4  # effort
            + charge * n * 4  # forgone (rewards.failure_charge)
            + credit * n * 4)  # credit (rewards.fuel_match: game)
    write = (A * 12 * 2  # control, perturb
             + A * 24 + 24  # pos, vel, ghost
             + 4 + A * 4 + 4  # step_count, effort, rng
             + charge * n * 4  # forgone
             + credit * n * 4  # credit
             + A * K.NUM_TERMS * 4  # reward terms
             + n * 4 + 4  # rewards
             + 4 + 4  # done, cause
             + (n + 1) * (dp + dc) * 4)  # observations and critic observations of both sides
    return {"total": read + write, "read": read, "write": write}


# ----------------------------------------------------------------------------- device roofline
def _copy_time(nbytes: int, device: str, steps: int) -> float:
    """Seconds per copy of an ``nbytes`` float32 tensor on ``device`` (its buffers freed on return)."""
    src = torch.empty(nbytes // 4, dtype=torch.float32, device=torch.device(device)).fill_(1.0)
    dst = torch.empty_like(src)
    sync(device)
    return timed(lambda: dst.copy_(src), device, steps=steps, warmup=2)


def measure_device(device: str) -> dict:
    """Copy bandwidth (read + write bytes / s of a large tensor copy) and fp32 rate (a large matmul)."""
    dev = torch.device(device)
    cuda = dev.type == "cuda"
    nbytes = (1 << 30) if cuda else (1 << 27)  # 1 GiB on a GPU, 128 MiB on a CPU
    bw = 2 * nbytes / _copy_time(nbytes, device, steps=10 if cuda else 5)
    N = 8192 if cuda else 2048
    x = torch.randn(N, N, device=dev)
    y = torch.randn(N, N, device=dev)
    if cuda:
        prev = torch.backends.cuda.matmul.allow_tf32
        torch.backends.cuda.matmul.allow_tf32 = False  # true fp32, not TF32 tensor cores
    t = timed(lambda: torch.mm(x, y), device, steps=10 if cuda else 3, warmup=2)
    if cuda:
        torch.backends.cuda.matmul.allow_tf32 = prev
    return {"copy_bytes_per_s": bw, "fp32_flops_per_s": 2.0 * N ** 3 / t, "matmul_n": N, "copy_bytes": nbytes,
            "torch_threads": torch.get_num_threads()}


# ----------------------------------------------------------------------------- 1-2: engine, torch
def default_sizes(device: str, cfg: dict) -> list[int]:
    if not device.startswith("cuda"):
        return list(CPU_SIZES)
    free, _ = torch.cuda.mem_get_info(torch.device(device))
    n = cfg["game"]["num_pursuers"]
    dp, _, dc = K.obs_dims_of(cfg)
    # per game: Warp buffers ~ the bytes above plus final state; the torch version keeps ~30 temporaries
    # of the (G, A+1, 3) state in the RK4 and the rollout copies: budget 40x the observation bytes
    per_game = 40 * (n + 1) * (dp + dc) * 4
    return [g for g in GPU_SIZES if g * per_game < 0.5 * free]


def bench_engine(cfg: dict, device: str, sizes: list[int], steps: int, log) -> list[dict]:
    from pewarp.torch_step import TorchOrbitGame

    rows = []
    cuda = device.startswith("cuda")
    for G in sizes:
        row = {"G": G}
        for graph in ([False, True] if cuda else [False]):
            game = Game(cfg, G, device, seed=1, use_graph=graph)
            game.t.actions.uniform_(-1.0, 1.0)
            s = timed(game.step, device, steps, warmup=3)
            row["warp_graph" if graph else "warp_plain"] = G / s
            del game
        if TorchOrbitGame.unsupported(cfg) is None:
            tg = TorchOrbitGame(cfg, G, device, seed=1)
            tg.actions.uniform_(-1.0, 1.0)
            s = timed(tg.step, device, max(2, steps // 2), warmup=2)
            row["torch"] = G / s
            del tg
        if cuda:
            torch.cuda.empty_cache()
        log(f"  G={G:>8}: " + ", ".join(f"{k} {v:,.0f}/s" for k, v in row.items() if k != "G"))
        rows.append(row)
    return rows


# ----------------------------------------------------------------------------- 4: training
def bench_train(cfg: dict, device: str, sizes: list[int], T: int, iters: int, log) -> list[dict]:
    """One warm-up iteration and ``iters`` timed iterations of the pursuer side per G.

    The rollout is ``SelfPlayRunner._rollout`` for one learning side, split open so that each part is
    timed (with the device synchronized at each boundary, which itself costs a little on a GPU):
    policy inference (alg.act), opponent inference (the frozen evader), env step (actions in, Warp
    step, fresh observations out), bookkeeping (alg.process_env_step), update (returns + PPO update).
    """
    from pewarp.rl.vecenv import other_side
    from pewarp.selfplay.runner import SelfPlayRunner

    rows = []
    for G in sizes:
        c = copy.deepcopy(cfg)
        c["train"]["num_steps_per_env"] = T
        mb = c["ppo"]["num_mini_batches"]
        if (G * T) % mb:
            log(f"  G={G}: skipped (ppo.num_mini_batches={mb} does not divide {G * T})")
            continue
        runner = SelfPlayRunner(c, None, device, num_games=G, seed=1, print_fn=lambda *a, **k: None)
        side = "pursuer"
        env, alg = runner.envs[side], runner.algs[side]
        opponent = env.opponent
        acc = {"act": 0.0, "opponent": 0.0, "env_step": 0.0, "process": 0.0, "update": 0.0}
        for it in range(iters + 1):
            part = dict.fromkeys(acc, 0.0)
            obs = env.get_observations()
            sync(device)
            t_it = time.perf_counter()
            with torch.inference_mode():
                for _ in range(T):
                    t0 = time.perf_counter()
                    actions = alg.act(obs)
                    sync(device)
                    t1 = time.perf_counter()
                    opp_actions = opponent(env.opponent_observations())
                    sync(device)
                    t2 = time.perf_counter()
                    runner.game.set_actions(side, actions)
                    runner.game.set_actions(other_side(side), opp_actions)
                    runner.game.step()
                    o, rew, dones, extras = env.collect()
                    sync(device)
                    t3 = time.perf_counter()
                    alg.process_env_step(o, rew, dones, extras)
                    obs = o
                    sync(device)
                    t4 = time.perf_counter()
                    part["act"] += t1 - t0
                    part["opponent"] += t2 - t1
                    part["env_step"] += t3 - t2
                    part["process"] += t4 - t3
                t5 = time.perf_counter()
                alg.compute_returns(obs)
            alg.train_mode()
            alg.update()
            sync(device)
            t6 = time.perf_counter()
            part["update"] = t6 - t5
            if it > 0:  # the first iteration warms up (allocations, autotuning)
                for k in acc:
                    acc[k] += part[k] / iters
                acc.setdefault("total", 0.0)
                acc["total"] += (t6 - t_it) / iters
        samples = G * runner.game.num_pursuers * T  # learner samples per iteration
        row = {"G": G, "T": T, "agent_samples_per_iter": samples,
               "agent_samples_per_s": samples / acc["total"],
               "game_steps_per_s": G * T / acc["total"],
               "seconds": {k: v for k, v in acc.items()},
               "fraction": {k: v / acc["total"] for k, v in acc.items() if k != "total"}}
        log(f"  G={G:>7} T={T}: {row['agent_samples_per_s']:,.0f} agent-samples/s; " +
            ", ".join(f"{k} {100 * v:.0f}%" for k, v in row["fraction"].items()))
        rows.append(row)
        runner.close()
        del runner
        if device.startswith("cuda"):
            torch.cuda.empty_cache()
    return rows


# ----------------------------------------------------------------------------- 5: compile times
COMPILE_SCRIPT = r"""
import sys, time, json
t_start = time.perf_counter()
import warp as wp
wp.config.kernel_cache_dir = sys.argv[1]
wp.config.quiet = True
sys.path.insert(0, sys.argv[4])
from pewarp.config import load_task
from pewarp.engine import Game
wp.init()
cfg = load_task(sys.argv[2])
t0 = time.perf_counter()
game = Game(cfg, 16, sys.argv[3], seed=0)
game.step()
wp.synchronize_device(sys.argv[3])
t1 = time.perf_counter()
print(json.dumps({"game_and_first_step_s": t1 - t0, "process_s": t1 - t_start}))
"""


def bench_compile(task: str, device: str, log) -> dict:
    """Cold: a fresh kernel cache dir, build a Game and step once; warm: the same with the filled cache."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="pewarp_kcache_") as cache:
        for label in ("cold", "warm"):
            p = subprocess.run([sys.executable, "-c", COMPILE_SCRIPT, cache, task, device, REPO],
                               capture_output=True, text=True, timeout=1200)
            if p.returncode != 0:
                raise RuntimeError(f"compile benchmark ({label}) failed:\n{p.stderr[-2000:]}")
            out[label] = json.loads(p.stdout.strip().splitlines()[-1])
            log(f"  {label}: Game + first step {out[label]['game_and_first_step_s']:.2f} s "
                f"(whole process {out[label]['process_s']:.2f} s)")
    return out
