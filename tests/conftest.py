"""Shared test fixtures: every Warp test runs on each device present (``cpu``, and ``cuda:0`` with a GPU)."""

from __future__ import annotations

import os

if os.environ.get("PYTEST_XDIST_WORKER"):  # one of several pytest-xdist workers: one torch thread each (and for the
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # CLIs they start), so the workers share the cores without
                                                   # waiting on each other's threads

import numpy as np
import pytest
import warp as wp

wp.config.quiet = True
wp.init()

DEVICES = ["cpu"] + (["cuda:0"] if wp.is_cuda_available() else [])
"""The Warp devices the tests run on."""


@pytest.fixture(params=DEVICES)
def device(request) -> str:
    """A Warp device name, one test instance per device present."""
    return request.param


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded NumPy generator (a fresh one per test, so that tests do not depend on their order)."""
    return np.random.default_rng(20250636)
