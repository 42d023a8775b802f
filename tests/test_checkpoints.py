"""Checkpoint faults: weights-only loading, every bad file a one-line error in every tool, SIGKILL at random
moments (also inside checkpoint writes) never costs more than save_interval iterations, and the same seed gives
bit-identical checkpoints and evaluation numbers."""

from __future__ import annotations

import os
import random
import re
import subprocess
import sys
import time
import warnings

import pytest
import torch

from pewarp.config import load_task
from pewarp.checkpoint import CheckpointError, load_checkpoint
from pewarp.selfplay.runner import SelfPlayRunner

from _helpers import Life
from _helpers import assert_identical as shared_assert_identical

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["policy.hidden_dims=[8]", "train.num_steps_per_env=4", "ppo.num_mini_batches=1", "ppo.num_learning_epochs=1",
        "selfplay.warmup_iterations=2"]
QUIET = {"print_fn": lambda *a, **k: None}


class Evil:
    """A pickle that makes a directory when it is unpickled (what a hostile checkpoint would do, harmlessly)."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A good checkpoint of orbit_2v1, one of orbit_3v1, and bad files of every kind, each also as the
    checkpoint.pt of a run directory of its own."""
    root = tmp_path_factory.mktemp("ckpts")
    good = str(root / "run2")
    r = SelfPlayRunner(load_task("orbit_2v1", TINY), good, "cpu", num_games=4, **QUIET)
    r.learn(phases=1, iterations=1)
    r.close()
    r3 = SelfPlayRunner(load_task("orbit_3v1", TINY), str(root / "run3"), "cpu", num_games=4, **QUIET)
    os.makedirs(r3.run_dir)
    r3.save()
    data = open(os.path.join(good, "checkpoint.pt"), "rb").read()
    sd = r.state_dict()
    bad = {}

    def put(name, content=None, obj=None):
        path = str(root / name)
        if obj is not None:
            torch.save(obj, path)
        else:
            with open(path, "wb") as f:
                f.write(content)
        bad[name] = path

    put("garbage.pt", random.Random(0).randbytes(5000))
    put("truncated.pt", data[: len(data) // 2])
    put("empty.pt", b"")
    put("task.pt", open(os.path.join(REPO, "tasks", "orbit_2v1.yaml"), "rb").read())
    put("tensor.pt", obj=torch.zeros(3))
    put("format2.pt", obj={**sd, "format": 2})
    put("damaged.pt", obj={k: v for k, v in sd.items() if k != "algs"})
    bad_cfg = {**sd, "cfg": {**sd["cfg"], "game": {**sd["cfg"]["game"], "substeps": -1}}}
    put("badcfg.pt", obj=bad_cfg)
    evil_cfg = {**sd, "cfg": {**sd["cfg"], "_meta": {**sd["cfg"]["_meta"], "x": Evil(str(root / "PWNED"))}}}
    put("evil.pt", obj=evil_cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # torch.jit is deprecated in recent torch
        torch.jit.script(torch.nn.Linear(2, 2)).save(str(root / "script.pt"))  # an exported policy.pt is one
    bad["script.pt"] = str(root / "script.pt")
    dirs = {}
    for name, path in bad.items():
        d = root / f"dir_{name[:-3]}"
        d.mkdir()
        os.link(path, d / "checkpoint.pt")
        dirs[name] = str(d)
    (root / "emptydir").mkdir()
    return {"root": str(root), "good": good, "run3": r3.run_dir, "bad": bad, "dirs": dirs,
            "emptydir": str(root / "emptydir"), "marker": str(root / "PWNED")}


MESSAGES = {
    "garbage.pt": "not a PyTorch checkpoint",
    "truncated.pt": "truncated or corrupt checkpoint",
    "empty.pt": "empty file, not a checkpoint",
    "task.pt": "not a PyTorch checkpoint",
    "tensor.pt": "not a pewarp checkpoint",
    "format2.pt": "checkpoint format 2, this pewarp reads format 1",
    "damaged.pt": "damaged checkpoint: 'algs' is missing",
    "badcfg.pt": "stored config: key 'game.substeps': must be >= 1",
    "evil.pt": "refused: it holds Python objects other than tensors",
    "script.pt": "a TorchScript model",
}


def test_checkpoints_hold_plain_types_and_load_weights_only(files):
    path = os.path.join(files["good"], "checkpoint.pt")
    raw = torch.load(path, map_location="cpu", weights_only=True)  # the weights-only unpickler accepts it
    assert raw["format"] == 1 and isinstance(raw["pool"]["rng"], tuple)
    ck = load_checkpoint(files["good"], expect_task="orbit_2v1")
    assert ck["_path"] == path and set(ck["algs"]) == {"pursuer", "evader"}
    # what the runner puts in a checkpoint is plain: NumPy values are converted, anything else refused
    import numpy as np

    from pewarp.checkpoint import plain

    assert plain({"a": np.float32(1.5), "b": [np.int64(2)], "c": np.zeros(2)})["c"].dtype == torch.float64
    with pytest.raises(TypeError, match=r"checkpoint\['x'\]: a Evil cannot go into a checkpoint"):
        plain({"x": Evil("nowhere")})


def test_a_hostile_checkpoint_is_refused_without_running_it(files):
    with pytest.raises(CheckpointError, match=r"evil.pt: refused: .*could run code from the file \(.*mkdir"):
        load_checkpoint(files["bad"]["evil.pt"])
    assert not os.path.exists(files["marker"]), "loading the checkpoint ran the code in it"


@pytest.mark.parametrize("name", sorted(MESSAGES))
def test_load_checkpoint_names_the_file_and_what_is_wrong(files, name):
    path = files["bad"][name]
    with pytest.raises(CheckpointError) as e:
        load_checkpoint(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: ") and MESSAGES[name] in msg and "\n" not in msg, msg
    with pytest.raises(CheckpointError, match=re.escape(MESSAGES[name])):  # the same as a run directory's
        load_checkpoint(files["dirs"][name])
    with pytest.raises(CheckpointError, match="no checkpoint.pt in this directory"):
        load_checkpoint(files["emptydir"])
    with pytest.raises(CheckpointError, match="no such file or directory"):
        load_checkpoint(os.path.join(files["root"], "nope.pt"))
    assert not os.path.exists(files["marker"])


# ------------------------------------------------------------------------------------------- every tool
def one_error_line(capsys, *names: str) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("error: "), err
    assert "Traceback" not in err[0] and all(n in err[0] for n in names), err
    return err[0]


def cli(name: str):
    import importlib

    return importlib.import_module(f"train.{name}")


def test_a_checkpoint_whose_state_does_not_fit_is_refused_in_one_line_on_resume(files, tmp_path, capsys):
    """A file that loads (right format, keys and config) but whose state does not fit its own config: its pool
    snapshot index points past the pool. Resuming it is a CheckpointError naming the file, never another exception,
    and ``train/run.py --resume`` prints that one line."""
    ck = load_checkpoint(files["good"])
    ck.pop("_path")
    ck["opponent_index"] = {"pursuer": 99, "evader": 0}
    run = tmp_path / "misfit"
    run.mkdir()
    torch.save(ck, str(run / "checkpoint.pt"))
    with pytest.raises(CheckpointError, match=r"misfit/checkpoint.pt: damaged checkpoint: its state does not fit its "
                                              r"own config \(IndexError"):
        SelfPlayRunner.resume(str(run), "cpu", **QUIET)
    assert cli("run").main(["--resume", str(run), "--device", "cpu"]) == 2
    one_error_line(capsys, str(run / "checkpoint.pt"), "damaged checkpoint: its state does not fit its own config")


def test_every_tool_answers_a_bad_checkpoint_with_one_line(files, capsys):
    run, ev, ex = cli("run"), cli("eval"), cli("export")
    for name, path in sorted(files["bad"].items()):
        d = files["dirs"][name]
        assert run.main(["--resume", d, "--device", "cpu"]) == 2, name
        one_error_line(capsys, os.path.join(d, "checkpoint.pt"), MESSAGES[name])
        assert ev.main(["--task", "orbit_2v1", "--pursuer", path, "--evader", "ref:flee", "--num_games", "2"]) == 2
        one_error_line(capsys, path, MESSAGES[name])
        assert ev.main(["--pursuer", d, "--evader", "ref:flee", "--num_games", "2"]) == 2  # its task from the file
        one_error_line(capsys, d, MESSAGES[name])
        assert ex.main(["--run", d, "--out", os.path.join(files["root"], "out")]) == 2
        one_error_line(capsys, d, MESSAGES[name])
    # a directory without a checkpoint, a file where a directory is expected, a missing path
    empty = files["emptydir"]
    assert run.main(["--resume", empty, "--device", "cpu"]) == 2
    one_error_line(capsys, empty, "no checkpoint.pt in this directory")
    assert run.main(["--resume", files["bad"]["garbage.pt"], "--device", "cpu"]) == 2
    one_error_line(capsys, "garbage.pt: --resume takes a run directory")
    assert ev.main(["--task", "orbit_2v1", "--pursuer", empty, "--evader", "ref:flee"]) == 2
    one_error_line(capsys, empty, "no checkpoint.pt in this directory")
    assert ex.main(["--run", empty]) == 2
    one_error_line(capsys, empty, "checkpoint.pt: no checkpoint there")
    assert ex.main(["--run", files["bad"]["garbage.pt"]]) == 2
    one_error_line(capsys, "garbage.pt: not a directory")
    # another task's checkpoint
    assert run.main(["--resume", files["run3"], "--task", "orbit_2v1", "--device", "cpu"]) == 2
    one_error_line(capsys, files["run3"], "checkpoint of task 'orbit_3v1', not 'orbit_2v1'")
    assert ev.main(["--task", "orbit_2v1", "--pursuer", files["run3"], "--evader", "ref:flee", "--num_games", "2"]) == 2
    one_error_line(capsys, files["run3"], "of task 'orbit_3v1' observes 30 values, the evaluation task orbit_2v1 has 24")
    assert ev.main(["--task", "drone_2v1", "--pursuer", files["good"], "--evader", "ref:flee", "--num_games", "2"]) == 2
    one_error_line(capsys, files["good"], "a policy of the orbit task 'orbit_2v1', the evaluation task drone_2v1 is a "
                                          "drone game")
    assert not os.path.exists(files["marker"])


def test_every_tool_answers_a_bad_task_file_with_one_line(files, capsys, tmp_path):
    from train import bench

    run, ev = cli("run"), cli("eval")
    text = open(os.path.join(REPO, "tasks", "orbit_2v1.yaml")).read()
    cases = {"garbage.yaml": (random.Random(1).randbytes(3000), "not a text file"),
             "empty.yaml": (b"", "empty file"),
             "half.yaml": (text[: len(text) // 2].encode(), "orbit_2v1"),  # some error naming the file
             "list.yaml": (b"- 1\n- 2\n", "expected a mapping of keys at the top level"),
             "broken.yaml": (b"task: [orbit\n", "not valid YAML at line"),
             "checkpoint.pt": (open(os.path.join(files["good"], "checkpoint.pt"), "rb").read(), "not a text file")}
    for name, (content, what) in cases.items():
        path = str(tmp_path / name)
        with open(path, "wb") as f:
            f.write(content)
        what = what if name != "half.yaml" else path
        assert run.main(["--task", path, "--log_dir", str(tmp_path / "runs")]) == 2
        one_error_line(capsys, path, what)
        assert ev.main(["--task", path, "--pursuer", "ref:guidance", "--evader", "ref:flee"]) == 2
        one_error_line(capsys, path, what)
        with pytest.raises(SystemExit) as e:
            bench.main(["--task", path, "--device", "cpu", "--skip-train", "--skip-compile"])
        assert e.value.code == 2
        one_error_line(capsys, path, what)
    for target, what in ((str(tmp_path), "a directory, not a task file"), (str(tmp_path / "no.yaml"), "no such task")):
        assert run.main(["--task", target]) == 2
        one_error_line(capsys, target, what)
        with pytest.raises(SystemExit):
            bench.main(["--task", target, "--device", "cpu"])
        one_error_line(capsys, target, what)


def test_run_cli_in_a_real_process_prints_one_line(files):
    """The issue's case: train/run.py --resume DIR with a garbage checkpoint.pt, as a real process."""
    p = subprocess.run([sys.executable, os.path.join(REPO, "train", "run.py"), "--resume", files["dirs"]["garbage.pt"],
                        "--device", "cpu"], capture_output=True, text=True, timeout=120, cwd=files["root"],
                       env={**os.environ, "PYTHONPATH": REPO})
    assert p.returncode == 2
    ours = [ln for ln in p.stderr.splitlines() if ln.strip() and not ln.startswith("Warp ")]  # Warp's driver notice
    assert ours == [f"error: {os.path.join(files['dirs']['garbage.pt'], 'checkpoint.pt')}: {MESSAGES['garbage.pt']} "
                    "(torch.save writes a zip archive; this is another kind of file)"], p.stderr


# ------------------------------------------------------------------------------------------- SIGKILL
def test_sigkill_at_random_moments_loses_at_most_save_interval(tmp_path):
    rng = random.Random(20250636)
    S, P, K, W = 2, 4, 60, 6  # save_interval; phases x iterations; warm-up (246 in all: 12 short lives kept about 30
    # on one 2-core machine and all 86 of a shorter run on a faster one, which left no kill to recover from)
    LIVES = 12  # half killed at a random moment, half inside a checkpoint write
    run_dir = str(tmp_path / "r")
    fresh = ["--task", "orbit_2v1", "--device", "cpu", "--num_games", "4", "--phases", str(P), "--iterations", str(K),
             "--log_dir", str(tmp_path), "--run_name", "r"] + sum((["--set", o] for o in TINY + [f"train.save_interval={S}", f"selfplay.warmup_iterations={W}"]), [])  # W after TINY's
    kept = 0  # iterations in the last checkpoint
    in_write = 0
    for k in range(LIVES):
        has_ckpt = os.path.isfile(os.path.join(run_dir, "checkpoint.pt"))
        life = Life(["--resume", run_dir, "--device", "cpu"] if has_ckpt else fresh, str(tmp_path))
        life.wait_for_progress()
        # it continues exactly after the checkpoint: no iteration skipped or repeated
        assert life.done()[0] == kept + 1, (k, life.done()[:3], kept)
        if k % 2:  # at a random moment of training
            time.sleep(rng.uniform(0.0, 0.4))
        else:  # while a checkpoint is being written: as soon as a temporary checkpoint file appears
            t0 = time.monotonic()
            while not any(".tmp" in f for f in os.listdir(run_dir)) and time.monotonic() - t0 < 30:
                time.sleep(0.0002)
        life.kill()
        in_write += any(".tmp" in f for f in os.listdir(run_dir))
        printed = max(life.done())  # iterations the process finished (and reported) before it died
        if not os.path.isfile(os.path.join(run_dir, "checkpoint.pt")):
            assert printed < S, f"no checkpoint after {printed} iterations"
            kept = 0
            continue
        ck = load_checkpoint(run_dir)  # the last checkpoint always loads
        now = sum(ck["iterations"].values())
        # an iteration is saved before its progress line is printed: the checkpoint may be one ahead
        assert kept <= now <= printed + 1 and printed - now <= S, (k, kept, now, printed)
        kept = now
    assert in_write >= 2, f"only {in_write} of {LIVES} kills landed inside a checkpoint write"  # typically 6-8
    assert 0 < kept < W + P * K
    # the run finishes from where the last kill left it
    last = Life(["--resume", run_dir, "--device", "cpu"], str(tmp_path))
    assert last.p.wait(300) == 0, last.p.stderr.read()
    last.t.join(30)
    last.p.stderr.close()
    assert last.done()[0] == kept + 1 and last.done()[-1] == W + P * K
    ck = load_checkpoint(run_dir)
    assert (ck["phase"], ck["iter_in_phase"], sum(ck["iterations"].values())) == (P + 1, 0, W + P * K)
    assert ck["iterations"] == {"pursuer": W + P * K // 2, "evader": P * K // 2}
    names = sorted(os.listdir(run_dir))  # the warm-up is a phase of its own
    assert [f"phase_{i:03d}.pt" for i in range(P + 1)] == [n for n in names if n.startswith("phase_")]
    assert not [n for n in names if ".tmp" in n], names  # the killed writes' leftovers were cleared


# ------------------------------------------------------------------------------------------- determinism
NOT_COMPARED = ("saved_at", "_path", "source")
"""Checkpoint keys that differ between two identical runs: the clock and where the file was read from."""


def assert_identical(a, b, where="checkpoint"):
    shared_assert_identical(a, b, where, NOT_COMPARED)


def test_same_seed_gives_bit_identical_checkpoints_and_evaluations(tmp_path):
    from pewarp import evaluate as E

    args = ["--task", "orbit_2v1", "--device", "cpu", "--num_games", "8", "--phases", "2", "--iterations", "2",
            "--log_dir", str(tmp_path), "--seed", "7"] + sum((["--set", o] for o in TINY + ["train.save_interval=1"]), [])
    procs = [subprocess.Popen([sys.executable, os.path.join(REPO, "train", "run.py")] + args + ["--run_name", name],
                              cwd=str(tmp_path), env={**os.environ, "PYTHONPATH": REPO}, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for name in ("a", "b")]
    for p in procs:
        assert p.wait(300) == 0, p.stderr.read()
        p.stderr.close()
    runs = [str(tmp_path / n) for n in ("a", "b")]
    for f in ("checkpoint.pt", "phase_000.pt", "phase_001.pt"):
        a, b = (load_checkpoint(os.path.join(r, f)) for r in runs)
        assert sum(a["iterations"].values()) > 0
        assert_identical(a, b)
    cfg = E.eval_config(load_checkpoint(runs[0])["cfg"])
    out = []
    for r in runs:
        for stochastic in (False, True):
            p, e = (E.load_policy(r, side, cfg, stochastic=stochastic) for side in ("pursuer", "evader"))
            res = E.evaluate(cfg, p, e, num_games=32)
            out.append((res.summary, res.dv_p, res.final_dist))
    for x, y in zip(out[:2], out[2:]):
        assert_identical(x[0], y[0], "summary")
        assert (x[1] == y[1]).all() and (x[2] == y[2]).all()


def test_evaluation_in_a_training_callback_leaves_the_trainings_rng_alone():
    """evaluate() seeds torch's global RNG for its sampled actions and gives the caller's state back: torch.rand
    after an evaluation draws what it draws without one, the evaluation's numbers still repeat for its seed, and a
    run that evaluates (sampled actions) after every iteration, as the learning benchmark does, trains bit for bit
    as the same run without the callback."""
    from pewarp import evaluate as E
    from pewarp.checkpoint import frozen

    cfg = load_task("orbit_2v1", TINY)
    ecfg = E.eval_config(cfg)

    def train(evaluations=None):
        r = SelfPlayRunner(cfg, None, "cpu", num_games=8, seed=3, **QUIET)
        actors = {s: frozen(r.algs[s].get_policy()) for s in ("pursuer", "evader")}  # copied before training

        def evaluate_now(*_):
            for s in actors:
                actors[s].load_state_dict(r.algs[s].get_policy().state_dict())
            p, e = (E.policy_fn(actors[s], stochastic=True) for s in ("pursuer", "evader"))
            return E.evaluate(ecfg, p, e, num_games=8, seed=5)

        callback = None if evaluations is None else (lambda *_: evaluations.append(evaluate_now()))
        r.learn(phases=2, iterations=1, callback=callback)
        r.close()
        return r, evaluate_now

    plain, evaluate_plain = train()
    torch.manual_seed(11)
    want = torch.rand(4)
    torch.manual_seed(11)
    first = evaluate_plain()
    assert torch.equal(torch.rand(4), want)  # the caller's stream goes on where it was
    torch.manual_seed(12)  # another caller state: the same evaluation
    again = evaluate_plain()
    assert_identical(first.summary, again.summary, "summary")
    assert (first.dv_p == again.dv_p).all() and (first.final_dist == again.final_dist).all()
    evaluated = []
    with_eval, _ = train(evaluated)
    assert len(evaluated) == sum(k for _, k, _ in plain.schedule(2, 1)) == 4  # 2 warm-up + 2 x 1 iterations
    for s in ("pursuer", "evader"):
        assert_identical(plain.algs[s].get_policy().state_dict(), with_eval.algs[s].get_policy().state_dict(), s)
    assert_identical(plain.iterations, with_eval.iterations, "iterations")
