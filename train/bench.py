#!/usr/bin/env python3
"""Performance benchmark of the batched games: engine, plain-torch comparison, training, compile times.

    python train/bench.py --task orbit_3v1 --device cpu
    python train/bench.py --task orbit_3v1 --device cuda:0 --json bench_gpu.json

Sections (all on the one device asked for, in one run):
  1. engine-only game-steps/s of the Warp step for G games (plain launches; on CUDA also CUDA graph
     replay), with ``wp.synchronize_device`` around every timed loop;
  2. the same orbital step written in plain batched PyTorch (``pewarp.torch_step``);
  3. analytic FLOP and bytes per game-step, and the fraction of the device's measured fp32 matmul rate
     and copy bandwidth that the engine reaches;
  4. end-to-end self-play training throughput (agent-samples/s) with the split of each iteration into
     env step, opponent inference, policy inference (alg.act), bookkeeping and PPO update;
  5. cold (fresh kernel cache) and warm compile times, in subprocesses.
Prints a table and, with ``--json``, writes every number.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys

# `python train/X.py` puts train/ on sys.path, not the repository root, and `train` is no installed package: add it
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import pewarp  # noqa: E402,F401  (first: it sets OpenMP's wait policy before torch loads)
import torch  # noqa: E402
import warp as wp  # noqa: E402

from pewarp.bench.speed import (  # noqa: E402
    bench_compile, bench_engine, bench_train, bytes_per_game_step, default_sizes, flops_per_game_step, measure_device)
from pewarp.config import ConfigError, error_line, load_task  # noqa: E402
from pewarp.engine import resolve_device  # noqa: E402


# ----------------------------------------------------------------------------- main
def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--task", default="orbit_3v1")
    p.add_argument("--device", default=None, help="cpu, cuda:0 ... (default: CUDA when present)")
    p.add_argument("--sizes", type=int, nargs="+", default=None,
                   help="numbers of games G (default: CPU 1024 4096 16384; GPU 1k..1M, as far as memory allows)")
    p.add_argument("--steps", type=int, default=None, help="timed steps per size (default: CPU 10, GPU 100)")
    p.add_argument("--train_sizes", type=int, nargs="+", default=None,
                   help="G for the training benchmark (default: CPU 256 1024; GPU 4096 16384 65536)")
    p.add_argument("--train_steps", type=int, default=None,
                   help="rollout length T per iteration (default: the task's num_steps_per_env; CPU 10)")
    p.add_argument("--train_iters", type=int, default=2, help="timed training iterations per size (after 1 warm-up)")
    p.add_argument("--threads", type=int, default=None,
                   help="torch CPU threads (default on CPU: 1, since Warp runs a CPU launch on one thread; "
                        "oversubscribed OpenMP threads on a loaded machine are also very noisy)")
    p.add_argument("--json", default=None, help="write all results to this JSON file")
    p.add_argument("--skip_train", action="store_true", help="skip the training benchmark")
    p.add_argument("--skip_compile", action="store_true", help="skip the compile-time benchmark")
    # The hyphen spellings of these options (before the tools settled on snake_case) still work, unlisted in --help.
    p.add_argument("--train-sizes", dest="train_sizes", type=int, nargs="+", default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)
    p.add_argument("--train-steps", dest="train_steps", type=int, default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    p.add_argument("--train-iters", dest="train_iters", type=int, default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    p.add_argument("--skip-train", dest="skip_train", action="store_true", default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)
    p.add_argument("--skip-compile", dest="skip_compile", action="store_true", default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)
    return p


def fmt(x: float) -> str:
    return f"{x:,.0f}" if x == x else "-"


def main(argv: list[str] | None = None) -> dict:
    args = parser().parse_args(argv)
    try:
        device = resolve_device(args.device)
        cfg = load_task(args.task)
    except (ConfigError, OSError, ValueError) as e:  # a bad task file or device: one line, exit status 2
        print(error_line(e), file=sys.stderr)
        raise SystemExit(2) from None
    cuda = device.startswith("cuda")
    if not cuda:
        torch.set_num_threads(args.threads or 1)
    elif args.threads:
        torch.set_num_threads(args.threads)
    log = lambda s: print(s, flush=True)  # noqa: E731
    sizes = args.sizes or default_sizes(device, cfg)
    steps = args.steps or (100 if cuda else 10)
    res = {"task": args.task, "device": device,
           "device_name": torch.cuda.get_device_name(torch.device(device)) if cuda else platform.processor() or platform.machine(),
           "cpu_count": os.cpu_count(), "torch_threads": torch.get_num_threads(),
           "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None, "warp": wp.__version__, "torch": torch.__version__,
           "command": " ".join([os.path.basename(sys.argv[0])] + (argv if argv is not None else sys.argv[1:]))}
    log(f"pewarp benchmark: task {args.task}, device {device} ({res['device_name']}), warp {wp.__version__}")

    log("device roofline (torch):")
    res["roofline"] = measure_device(device)
    log(f"  copy {res['roofline']['copy_bytes_per_s'] / 1e9:.1f} GB/s, fp32 matmul "
        f"{res['roofline']['fp32_flops_per_s'] / 1e9:.1f} GFLOP/s")
    res["flops_per_game_step"] = flops_per_game_step(cfg)
    res["bytes_per_game_step"] = bytes_per_game_step(cfg)
    F, B = res["flops_per_game_step"]["total"], res["bytes_per_game_step"]["total"]
    log(f"  per game-step: {F} FLOP, {B} bytes (arithmetic intensity {F / B:.1f} FLOP/byte)")

    log(f"engine-only ({steps} timed steps per size):")
    res["engine"] = bench_engine(cfg, device, sizes, steps, log)
    for row in res["engine"]:
        best = max(v for k, v in row.items() if k.startswith("warp"))
        row["warp_flop_fraction"] = best * F / res["roofline"]["fp32_flops_per_s"]
        row["warp_bw_fraction"] = best * B / res["roofline"]["copy_bytes_per_s"]

    if not args.skip_train:
        T = args.train_steps or (10 if not cuda else cfg["train"]["num_steps_per_env"])
        tsizes = args.train_sizes or ([256, 1024] if not cuda else [4096, 16384, 65536])
        log(f"self-play training, pursuer side (T={T}, {args.train_iters} timed iterations):")
        res["train"] = bench_train(cfg, device, tsizes, T, args.train_iters, log)
    if not args.skip_compile:
        log("compile times (subprocess, fresh kernel cache then the same cache):")
        res["compile"] = bench_compile(args.task, device, log)

    # ---- table
    log("")
    log("| G | Warp plain [game-steps/s] |" + (" Warp graph |" if cuda else "") +
        " torch [game-steps/s] | Warp/torch | GFLOP/s (% fp32 peak) | GB/s (% copy bw) |")
    log("|---|---|" + ("---|" if cuda else "") + "---|---|---|---|")
    for row in res["engine"]:
        best = max(v for k, v in row.items() if k.startswith("warp_") and not k.endswith("fraction"))
        tr = row.get("torch", float("nan"))
        log(f"| {row['G']:,} | {fmt(row['warp_plain'])} |" + (f" {fmt(row['warp_graph'])} |" if cuda else "") +
            f" {fmt(tr)} | {best / tr:.1f}x | {best * F / 1e9:.2f} ({100 * row['warp_flop_fraction']:.1f}%) |"
            f" {best * B / 1e9:.2f} ({100 * row['warp_bw_fraction']:.1f}%) |")
    if res.get("train"):
        log("")
        log("| G | T | agent-samples/s | game-steps/s | env step | opponent | alg.act | process_env_step | PPO update |")
        log("|---|---|---|---|---|---|---|---|---|")
        for r in res["train"]:
            f = r["fraction"]
            log(f"| {r['G']:,} | {r['T']} | {fmt(r['agent_samples_per_s'])} | {fmt(r['game_steps_per_s'])} | "
                f"{100 * f['env_step']:.0f}% | {100 * f['opponent']:.0f}% | {100 * f['act']:.0f}% | "
                f"{100 * f['process']:.0f}% | {100 * f['update']:.0f}% |")
    if res.get("compile"):
        c = res["compile"]
        log("")
        log(f"compile: cold {c['cold']['game_and_first_step_s']:.2f} s, warm {c['warm']['game_and_first_step_s']:.2f} s "
            "(Game construction + first step, in a fresh process)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
        log(f"wrote {args.json}")
    return res


if __name__ == "__main__":
    main()
