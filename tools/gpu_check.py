#!/usr/bin/env python3
"""CUDA smoke check of the engine and its throughput up to a million games (the 1M-game row of BENCHMARKS.md).

    python tools/gpu_check.py                                    # orbit_3v1 on cuda:0, G = 4,096 .. 1,048,576
    python tools/gpu_check.py --task drone_2v1 --sizes 4096 65536
    python tools/gpu_check.py --device cpu --sizes 256 --train_games 64     # on the CPU (no CUDA graphs)

Needs the project installed (``pip install -e .``) and a CUDA device (``--device cpu`` runs it on the CPU, where
only small ``--sizes`` finish quickly). Prints, in this order:

- the cold compile and first step of ``Game`` (in a fresh, temporary Warp kernel cache);
- for each G, game-steps/s of the Warp step with plain launches and with CUDA graph replay (``--steps`` timed steps
  after 5 warm-up steps, uniformly random actions), and whether every observation and reward stayed finite;
- the wall time of a short self-play training run (2 phases x 2 PPO iterations at ``--train_games`` games, the
  task's warm-up phase left out).

Writes nothing: the kernel cache is a temporary directory removed at the end, and the training run keeps no run
directory. ``train/bench.py`` is the full benchmark (torch comparison, training split, compile times, JSON).
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="orbit_3v1", help="task name in tasks/ or a YAML path")
    p.add_argument("--device", default="cuda:0", help="Warp/torch device (default cuda:0)")
    p.add_argument("--sizes", type=int, nargs="+", default=[4096, 65536, 262144, 1048576], help="numbers of games G")
    p.add_argument("--steps", type=int, default=200, help="timed steps per size and launch mode")
    p.add_argument("--train_games", type=int, default=16384, help="games of the short training run")
    return p


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    import warp as wp

    cache = tempfile.mkdtemp(prefix="pewarp_kernels_")
    wp.config.kernel_cache_dir = cache  # before anything initializes Warp: the first Game compiles cold
    try:
        run(args, wp)
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def step_rate(game, steps: int) -> float:
    """Game-steps/s of ``game`` under uniformly random actions: 5 warm-up steps, then ``steps`` timed ones, the
    device synchronized before and after (also used by tools/gpu_ab.py)."""
    import torch
    import warp as wp

    dev, G = game.device, game.num_games
    game.set_actions("pursuer", torch.rand(G * game.num_pursuers, 3, device=dev) * 2 - 1)
    game.set_actions("evader", torch.rand(G, 3, device=dev) * 2 - 1)
    for _ in range(5):
        game.step()
    wp.synchronize_device(dev)
    t0 = time.perf_counter()
    for _ in range(steps):
        game.step()
    wp.synchronize_device(dev)
    return steps * G / (time.perf_counter() - t0)


def run(args: argparse.Namespace, wp) -> None:
    import torch

    from pewarp.config import load_task
    from pewarp.engine import Game
    from pewarp.selfplay.runner import SelfPlayRunner

    dev = args.device
    cfg = load_task(args.task)
    t0 = time.time()
    g = Game(cfg, 4096, dev)
    g.step()
    wp.synchronize_device(dev)
    print(f"cold compile + first step ({dev}): {time.time() - t0:.1f} s", flush=True)
    del g
    for G in args.sizes:
        for graph in (False, True):
            g = Game(cfg, G, dev, use_graph=graph)
            rate = step_rate(g, args.steps)
            ok = torch.isfinite(g.t.obs_p).all().item() and torch.isfinite(g.t.rew_p).all().item()
            print(f"G={G:>8} graph={graph!s:5}: {rate:.3e} game-steps/s finite={ok}", flush=True)
            del g
    # without the task's warm-up phase, so that the check stays short; run_dir None: nothing is written
    r = SelfPlayRunner(load_task(args.task, ["selfplay.warmup_iterations=0"]), None, dev, args.train_games)
    t0 = time.time()
    r.learn(2, 2)
    print(f"train 2 phases x 2 iterations (no warm-up) at {args.train_games} games: {time.time() - t0:.1f} s",
          flush=True)
    r.close()


if __name__ == "__main__":
    main()
