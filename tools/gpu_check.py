import os, sys, time, tempfile
import warp as wp
wp.config.kernel_cache_dir = tempfile.mkdtemp()
sys.path.insert(0, os.getcwd())
import torch, numpy as np
from pewarp.config import load_task
from pewarp.engine import Game
cfg = load_task("orbit_3v1")
t0 = time.time()
g = Game(cfg, 4096, "cuda:0")
g.step(); wp.synchronize()
print(f"cold compile + first step (cuda): {time.time()-t0:.1f} s", flush=True)
for G in (4096, 65536, 262144, 1048576):
    for graph in (False, True):
        g = Game(cfg, G, "cuda:0", use_graph=graph)
        a = (torch.rand(G * 3, 3, device="cuda:0") * 2 - 1)
        g.set_actions("pursuer", a); g.set_actions("evader", torch.rand(G, 3, device="cuda:0") * 2 - 1)
        for _ in range(5): g.step()
        wp.synchronize()
        N = 200
        t0 = time.perf_counter()
        for _ in range(N): g.step()
        wp.synchronize()
        dt = time.perf_counter() - t0
        ok = torch.isfinite(g.t.obs_p).all().item() and torch.isfinite(g.t.rew_p).all().item()
        print(f"G={G:>8} graph={graph!s:5}: {N*G/dt:.3e} game-steps/s finite={ok}", flush=True)
        del g
from pewarp.selfplay.runner import SelfPlayRunner
r = SelfPlayRunner(cfg, "/tmp/gpu_run", "cuda:0", 16384)
t0 = time.time()
r.learn(2, 2)
print(f"train 2x3 it at 16384 games: {time.time()-t0:.1f} s")
