"""A/B of the engine step on CUDA: the tree given as argv[1] (its pewarp/ and tasks/)."""
import sys, time
sys.path.insert(0, sys.argv[1])
import torch, warp as wp
from pewarp.config import load_task
from pewarp.engine import Game
import pewarp
for task in ("orbit_3v1", "drone_2v1"):
    cfg = load_task(task)
    for G in (65536, 1048576):
        g = Game(cfg, G, "cuda:0")
        g.set_actions("pursuer", torch.rand(G * g.num_pursuers, 3, device="cuda:0") * 2 - 1)
        g.set_actions("evader", torch.rand(G, 3, device="cuda:0") * 2 - 1)
        for _ in range(5): g.step()
        wp.synchronize()
        t0 = time.perf_counter()
        for _ in range(200): g.step()
        wp.synchronize()
        print(f"{pewarp.__file__.split('/pewarp/')[0]:>30} {task} G={G:>8}: {200*G/(time.perf_counter()-t0):.3e} game-steps/s", flush=True)
        del g
