"""Self-play training and evaluation over two processes of this host (torch.distributed, gloo on the CPU).

Two workers (this file run as a script, with torchrun's environment variables) train one run and each saves what
it holds: weights, optimizer, normalizers, pool, curriculum and counters must be identical on both ranks, the
games different, and gradients and normalizer statistics really combined (the run differs from one process's).
The workers go on through the command-line tools: train/run.py resumes the run on both (identically again) and
train/eval.py splits an evaluation over them that equals the one-process evaluation. A run of train/run.py under
``torch.distributed.run`` writes one set of files and progress lines and one process resumes it; bad launches
are answered with one line.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys

import pytest
import torch
from _helpers import PROGRESS, assert_identical

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["policy.hidden_dims=[8]", "train.num_steps_per_env=4", "ppo.num_mini_batches=2", "ppo.num_learning_epochs=2",
        "train.save_interval=1"]
SYNC = TINY + ["selfplay.warmup_iterations=2", "curriculum.by=games", "curriculum.episodes=400",
               "selfplay.opponent_sampling=pfsp", "selfplay.latest_prob=0.0", "selfplay.anchor_prob=0.5"]
"""The in-process workers' task: every synchronised path (the curriculum by games ended, PFSP's win counts, anchors,
the adaptive learning rate over several mini-batches) in use."""
CLI = TINY + ["selfplay.warmup_iterations=1"]
NOT_COMPARED = ("saved_at", "torch_rng")  # rank 0's torch stream goes into the checkpoint; other ranks have their own


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def env(**extra) -> dict:
    out = {k: v for k, v in os.environ.items() if k not in ("WORLD_SIZE", "RANK", "LOCAL_RANK", "LOCAL_WORLD_SIZE",
                                                            "MASTER_ADDR", "MASTER_PORT")}
    return {**out, "PYTHONPATH": REPO, "OMP_NUM_THREADS": "1", **extra}


def torchrun(args: list[str], cwd: str, n: int = 2) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "torch.distributed.run", f"--nproc_per_node={n}", "--master_addr=127.0.0.1",
           f"--master_port={free_port()}"] + args
    return subprocess.run(cmd, cwd=cwd, env=env(), capture_output=True, text=True, timeout=900)


def ranks(args: list[str], cwd: str, n: int = 2) -> list[subprocess.Popen]:
    """``n`` processes of ``python args`` with the environment torchrun gives its workers (without its launcher;
    ``n`` = 1: one plain process), waited for, each with its ``out`` and ``err`` text; all must succeed."""
    port = free_port()
    ranks = [{}] if n == 1 else [dict(WORLD_SIZE=str(n), RANK=str(k), LOCAL_RANK=str(k), LOCAL_WORLD_SIZE=str(n),
                                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port)) for k in range(n)]
    procs = [subprocess.Popen([sys.executable] + args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=env(**r)) for r in ranks]
    for p in procs:
        p.out, p.err = p.communicate(timeout=900)
    assert [p.returncode for p in procs] == [0] * n, "".join(p.out + p.err for p in procs)
    return procs


def sets(overrides) -> list[str]:
    return sum((["--set", o] for o in overrides), [])


def done(stdout: str) -> list[int]:
    return [int(m.group(1)) for ln in stdout.splitlines() if (m := PROGRESS.search(ln))]


def same(a, b, where="state") -> None:
    """``a`` and ``b`` identical bit for bit (``_helpers.assert_identical``), but for ``NOT_COMPARED``."""
    assert_identical(a, b, where, NOT_COMPARED)


def run_files(run: str) -> list[str]:
    out = []
    for base, _, names in os.walk(run):
        out += [os.path.relpath(os.path.join(base, n), run) for n in names]
    return sorted(out)


# ------------------------------------------------------------------------------------------- two ranks, one model
def eval_args(ck: str) -> list[str]:
    """train/eval.py's arguments of the split-evaluation test: a match-up, a 2 x 2 cross-play and Table 8 (two
    pursuers, nominal and perturbed), sampled actions, games of at most 20 decisions."""
    return ["--pursuer", ck, "--evader", "ref:flee", "--pursuers", f"ours={ck}", "ref:guidance", "--evaders", ck,
            "ref:flee", "--perturbation", "0.05", "--num_games", "16", "--stochastic", "--device", "cpu",
            "--set", "game.horizon=12000"]


def worker(out_dir: str, run_dir: str) -> None:
    """One rank (torchrun's variables in the environment), in three stages with this rank's state saved after each:
    train SYNC through the runner; resume rank 0's run for one more phase through train/run.py; evaluate the run's
    phase_002.pt through train/eval.py (rank 0 writes ``two.json``)."""
    from pewarp.config import load_task
    from pewarp.selfplay import distributed as D
    from pewarp.checkpoint import plain
    from pewarp.selfplay.runner import SelfPlayRunner
    from train import eval as ev
    from train import run

    torch.set_num_threads(1)
    launch = D.from_env()
    D.quiet_unless_main(launch)  # (as the tools do)
    assert D.init(launch, "cpu", timeout_s=300) and D.world_size() == 2 and D.rank() == launch.rank
    r = SelfPlayRunner(load_task("orbit_2v1", SYNC), run_dir, "cpu", num_games=16, seed=5, print_fn=print)
    r.write_config()
    first = r.game.t.pos.clone()  # the first games of this rank
    ended = [0]  # games ended on this rank alone
    step = r.game.step

    def counted():
        step()
        ended[0] += int(r.game.t.done.sum())

    r.game.step = counted
    r.learn(phases=2, iterations=2)
    r.close()
    keep = plain({"state": r.state_dict(), "first_pos": first, "ended": ended[0],
                  "stats": [{k: float(v) for k, v in row["stats"].items()} for row in r.history]})
    torch.save(keep, os.path.join(out_dir, f"rank{launch.rank}.pt"))
    D.barrier()  # rank 0's checkpoint is on disk
    resumed = []  # the runner train/run.py builds
    close = SelfPlayRunner.close
    SelfPlayRunner.close = lambda self: (resumed.append(self), close(self))[1]
    assert run.main(["--resume", run_dir, "--phases", "3", "--device", "cpu"]) == 0
    torch.save({"state": resumed[0].state_dict()}, os.path.join(out_dir, f"rank{launch.rank}_resumed.pt"))
    assert ev.main(eval_args(os.path.join(run_dir, "phase_002.pt")) + ["--json", os.path.join(out_dir, "two.json")]) == 0
    assert D.active()  # (the tools leave a process group they did not start alone)
    D.shutdown()


@pytest.fixture(scope="module")
def workers(tmp_path_factory):
    """The two workers' directory, run directory and processes (their output as ``out``, ``err``)."""
    root = tmp_path_factory.mktemp("dist_workers")
    run = str(root / "run")
    return root, run, ranks([os.path.abspath(__file__), str(root), run], str(root))


def test_two_processes_train_one_model_on_games_of_their_own(workers):
    from pewarp.config import load_task
    from pewarp.selfplay.runner import SelfPlayRunner

    root, run, procs = workers
    a, b = (torch.load(str(root / f"rank{k}.pt"), weights_only=True) for k in range(2))
    # everything the ranks hold of the run is identical: both learners (weights, optimizer state, the observation
    # normalizers), the pool with its RNG and PFSP records, the curriculum, the counters and the schedule
    same(a["state"], b["state"])
    assert not torch.equal(a["state"]["torch_rng"], b["state"]["torch_rng"])  # each rank explores its own way
    st = a["state"]
    assert st["world_size"] == 2 and st["iterations"] == {"pursuer": 4, "evader": 2}
    assert [s["tag"] for s in st["pool"]["snapshots"]["pursuer"]] == ["init", "warmup", "phase2"]
    assert any(s.get("games", 0) > 0 for s in st["pool"]["snapshots"]["evader"])  # PFSP outcomes recorded
    # the games differ: no first game of rank 1 is one of rank 0's
    p0, p1 = (x["first_pos"].reshape(16, -1) for x in (a, b))
    assert torch.cdist(p0, p1).min() > 0
    # the curriculum counts the games ended on both ranks, and so do the logged statistics
    assert a["ended"] > 0 and b["ended"] > 0
    assert st["curriculum"]["episodes"] == a["ended"] + b["ended"] == sum(s["games"] for s in a["stats"])
    same(a["stats"], b["stats"], "stats")
    # against one process of the same seed: rank 0 plays the same games, but the learners were trained on both
    # ranks' gradients and normalizer statistics
    one = SelfPlayRunner(load_task("orbit_2v1", SYNC), None, "cpu", num_games=16, seed=5, print_fn=lambda *a, **k: None)
    assert torch.equal(one.game.t.pos.reshape(16, -1), p0)
    one.learn(phases=2, iterations=2)
    alone = one.state_dict()
    for side in ("pursuer", "evader"):
        mine, theirs = st["algs"][side]["actor_state_dict"], alone["algs"][side]["actor_state_dict"]
        assert int(mine["obs_normalizer.count"]) == 2 * int(theirs["obs_normalizer.count"]) > 0
        assert not torch.equal(mine["mlp.0.weight"], theirs["mlp.0.weight"])
    # rank 0 alone printed (progress lines of the training, the resume and the evaluation) and wrote the run
    # directory: every TensorBoard file carries its process id
    assert done(procs[0].out) == [1, 2, 3, 4, 5, 6, 7, 8] and procs[1].out == ""
    files = run_files(run)
    events = [f for f in files if "tfevents" in f]
    assert {f.split(os.sep)[0] for f in events} == {"pursuer", "evader"}, files
    assert all(f.split(".")[-2] == str(procs[0].pid) for f in events), (procs[0].pid, files)
    assert [f for f in files if "tfevents" not in f] == ["checkpoint.pt", "config.yaml", "phase_000.pt",
                                                         "phase_001.pt", "phase_002.pt", "phase_003.pt"], files


def test_two_processes_resume_a_two_process_run_identically(workers):
    from pewarp.checkpoint import load_checkpoint

    root, run, procs = workers
    st = torch.load(str(root / "rank0.pt"), weights_only=True)["state"]
    ra, rb = (torch.load(str(root / f"rank{k}_resumed.pt"), weights_only=True)["state"] for k in range(2))
    same(ra, rb)  # train/run.py --resume on two ranks: one model again
    assert ra["iterations"] == {"pursuer": 4, "evader": 4} and ra["phase"] == 4 and ra["world_size"] == 2
    assert ra["curriculum"]["episodes"] > st["curriculum"]["episodes"]
    assert "resuming " in procs[0].out and "trained so far by" not in procs[0].out
    same(load_checkpoint(run)["algs"], ra["algs"])  # what rank 0 wrote


def test_evaluation_split_over_two_processes_equals_one_process(workers, capsys):
    from train.eval import main

    root, run, procs = workers
    assert len(re.findall(r"\] ours vs ", procs[0].out)) == 2  # rank 0 reports every match-up once
    assert main(eval_args(os.path.join(run, "phase_002.pt")) + ["--json", str(root / "one.json")]) == 0
    capsys.readouterr()
    a, b = (json.load(open(root / f"{n}.json")) for n in ("two", "one"))
    assert a.pop("command") and b.pop("command")
    assert len(a["cross_play"]["summaries"]) == 2 and len(a["perturbation"]["rows"]) == 2
    same(a, b, "results")


# ------------------------------------------------------------------------------------------- the command line
@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """A two-process run of train/run.py under torch.distributed.run: (root, run directory, its output)."""
    root = str(tmp_path_factory.mktemp("dist_cli"))
    out = torchrun([os.path.join(REPO, "train", "run.py"), "--task", "orbit_2v1", "--device", "cpu", "--num_games", "16",
                    "--phases", "2", "--iterations", "2", "--seed", "3", "--log_dir", root, "--run_name", "a"]
                   + sets(CLI), root)
    assert out.returncode == 0, out.stdout + out.stderr
    return root, os.path.join(root, "a"), out


def test_torchrun_writes_one_run_that_one_process_resumes(cli_run):
    from pewarp.checkpoint import load_checkpoint
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    root, run, out = cli_run
    assert done(out.stdout) == [1, 2, 3, 4, 5]  # one progress line per iteration: rank 0's
    assert out.stdout.count("run directory ") == 1 and out.stdout.count("done in ") == 1
    files = run_files(run)
    assert [f for f in files if "tfevents" not in f] == ["checkpoint.pt", "config.yaml", "phase_000.pt",
                                                         "phase_001.pt", "phase_002.pt"], files
    assert [f.split(os.sep)[0] for f in files if "tfevents" in f] == ["evader", "pursuer"], files
    ck = load_checkpoint(run)
    assert ck["world_size"] == 2 and ck["iterations"] == {"pursuer": 3, "evader": 2} and ck["phase"] == 3
    # one process continues the two-process run for one more (evader) phase, with the checkpoint's 16 games
    one = ranks([os.path.join(REPO, "train", "run.py"), "--resume", run, "--phases", "3", "--device", "cpu"], root, 1)[0]
    assert done(one.out) == [6, 7] and "16 games on cpu" in one.out and "trained so far by 2 processes" in one.out
    ck2 = load_checkpoint(run)
    assert ck2["world_size"] == 1 and ck2["iterations"] == {"pursuer": 3, "evader": 4} and ck2["phase"] == 4
    assert [s["tag"] for s in ck2["pool"]["snapshots"]["evader"]] == ["init", "phase1", "phase3"]
    assert [f for f in run_files(run) if "tfevents" not in f][-2:] == ["phase_002.pt", "phase_003.pt"]
    ea = EventAccumulator(os.path.join(run, "evader"))  # the evader's steps continue across the resume, once each
    ea.Reload()
    assert [e.step for e in ea.Scalars("Game/success_rate")] == [0, 1, 2, 3]


# ------------------------------------------------------------------------------------------- bad launches
def torchrun_env(monkeypatch, rank=0, master=True):
    for k, v in {"WORLD_SIZE": "2", "RANK": str(rank), "LOCAL_RANK": str(rank), "LOCAL_WORLD_SIZE": "2"}.items():
        monkeypatch.setenv(k, v)
    if master:
        monkeypatch.setenv("MASTER_ADDR", "127.0.0.1")
        monkeypatch.setenv("MASTER_PORT", str(free_port()))
    else:
        monkeypatch.delenv("MASTER_ADDR", raising=False)
        monkeypatch.delenv("MASTER_PORT", raising=False)


def one_line(capsys, rc, *words) -> None:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert rc == 2 and len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0], err
    assert all(w in err[0] for w in words), err


def test_bad_launches_get_one_line_from_rank_0(monkeypatch, capsys, tmp_path):
    from pewarp.selfplay import distributed as D
    from train import eval as ev
    from train import run

    base = ["--task", "orbit_2v1", "--log_dir", str(tmp_path), "--num_games", "4"]
    torchrun_env(monkeypatch)
    one_line(capsys, run.main(base + ["--algo", "sac", "--device", "cpu"]), "--algo sac", "does not run under torchrun")
    one_line(capsys, run.main(base + ["--device", "cuda"]), "torchrun started 2 processes", "no CUDA device is visible")
    monkeypatch.setattr(D, "cuda_devices", lambda: 1)
    one_line(capsys, run.main(base + ["--device", "cuda"]), "started 2 processes on this host with --device cuda",
             "but 1 CUDA device is visible", "--nproc_per_node 1")
    one_line(capsys, ev.main(["--league", "ref:flee", "ref:idle", "--task", "orbit_2v1"]), "--league, --exploit and --ablation_exploit")
    torchrun_env(monkeypatch, master=False)
    one_line(capsys, run.main(base + ["--device", "cpu"]), "WORLD_SIZE=2 is set but MASTER_ADDR is not")
    torchrun_env(monkeypatch, rank=1)  # every rank refuses the same input; rank 0 alone prints it
    assert run.main(base + ["--algo", "sac", "--device", "cpu"]) == 2
    assert capsys.readouterr().err == ""
    torchrun_env(monkeypatch)
    monkeypatch.setenv("LOCAL_RANK", "5")
    one_line(capsys, run.main(base + ["--device", "cpu"]), "RANK=0, LOCAL_RANK=5 do not fit WORLD_SIZE=2")
    assert not os.listdir(tmp_path)  # nothing was written
    assert not D.active()


if __name__ == "__main__":  # a worker of test_two_processes_train_one_model_on_games_of_their_own
    worker(sys.argv[1], sys.argv[2])
