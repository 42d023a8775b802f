"""Smoke test of the benchmark script: minimal sizes, every section but the compile subprocesses."""

from __future__ import annotations

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "train"))

import bench  # noqa: E402


def test_bench_main_minimal(tmp_path):
    path = tmp_path / "bench.json"
    res = bench.main(["--task", "orbit_3v1", "--device", "cpu", "--sizes", "32", "--steps", "2",
                      "--train-sizes", "8", "--train-steps", "4", "--train-iters", "1", "--skip-compile",
                      "--json", str(path)])
    data = json.loads(path.read_text())
    row = data["engine"][0]
    assert row["G"] == 32 and row["warp_plain"] > 0 and row["torch"] > 0
    assert data["flops_per_game_step"]["total"] > 0 and data["bytes_per_game_step"]["total"] > 0
    assert data["train"][0]["agent_samples_per_s"] > 0
    assert abs(sum(data["train"][0]["fraction"].values()) - 1.0) < 0.05
    assert res["device"] == "cpu"


def test_counts_scale_with_agents():
    from pewarp.bench.speed import flops_per_game_step
    from pewarp.config import load_task

    cfg = load_task("orbit_3v1")
    f = flops_per_game_step(cfg)
    # propagation dominates: substeps x (agents + ghost) x RK4 (4 acceleration evaluations)
    assert f["propagation"] >= cfg["game"]["substeps"] * 5 * 4 * f["accel_eval"]
    assert f["propagation"] / f["total"] > 0.8
