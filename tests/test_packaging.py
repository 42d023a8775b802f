"""A non-editable install ships the task files: build the wheel, install it into a temporary venv, and load
every task from another folder (no network: the build uses the installed setuptools)."""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
import zipfile

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TASK_FILES = sorted(glob.glob(os.path.join(REPO, "tasks", "*.yaml")))


def test_wheel_carries_the_tasks_and_a_plain_install_finds_them(tmp_path):
    setuptools = pytest.importorskip("setuptools", reason="building the wheel offline needs setuptools installed")
    if int(setuptools.__version__.split(".")[0]) < 68:
        pytest.skip(f"setuptools {setuptools.__version__} < 68 (pyproject.toml's build requirement)")
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(os.path.join(REPO, name), src / name)
    for name in ("pewarp", "tasks"):
        shutil.copytree(os.path.join(REPO, name), src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    subprocess.run(pip + ["wheel", "--no-deps", "--no-build-isolation", "--no-index", "-w", str(tmp_path / "dist"),
                          str(src)], check=True, env=env, capture_output=True, timeout=120)
    (wheel,) = glob.glob(str(tmp_path / "dist" / "pewarp-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        assert TASK_FILES
        for path in TASK_FILES:
            inside = f"pewarp/_tasks/{os.path.basename(path)}"
            assert inside in names, f"{inside} is not in the wheel"
            assert z.read(inside) == open(path, "rb").read()
    for path in glob.glob(os.path.join(REPO, "pewarp", "**", "*.py"), recursive=True):
        rel = os.path.relpath(path, REPO).replace(os.sep, "/")
        assert rel in names, f"{rel} is not in the wheel (add its package to [tool.setuptools] packages)"
    # a plain (non-editable) install into a fresh venv, used from another folder
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(venv)], check=True,
                   timeout=120)
    py = str(venv / ("Scripts" if os.name == "nt" else "bin") / "python")
    subprocess.run([py, "-m", "pip", "--disable-pip-version-check", "-q", "install", "--no-deps", "--no-index",
                    wheel], check=True, env=env, capture_output=True, timeout=120)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    code = ("import os, pewarp, pewarp.config as c\n"
            "print(os.path.dirname(pewarp.__file__)); print(c.TASKS_DIR)\n"
            "for t in sorted(f[:-5] for f in os.listdir(c.TASKS_DIR)): print(c.load_task(t)['task'])\n")
    out = subprocess.run([py, "-c", code], cwd=str(elsewhere), env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    pkg, tasks, *loaded = out.stdout.split()
    assert pkg.startswith(str(venv)) and tasks == os.path.join(pkg, "_tasks")
    assert loaded == [os.path.basename(p)[:-5] for p in TASK_FILES]
