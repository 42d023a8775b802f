"""Adapters for other RL libraries (optional extra ``pip install -e ".[envs]"``: PettingZoo, Gymnasium).

* ``PursuitEvasionParallelEnv`` / ``ParallelGameBatch`` (``pewarp.interop.pettingzoo_env``): PettingZoo
  ``ParallelEnv`` of one game, and a small batch of games exposed game by game.
* ``OneSideVectorEnv`` (``pewarp.interop.gym_vector``): Gymnasium ``VectorEnv`` of one side over G games
  on the engine's device, the other side played by a frozen policy or a ``ref:`` opponent.

The names are imported lazily, so that ``import pewarp.interop`` works without the extra installed and
a missing package is named when an adapter is used.
"""

from __future__ import annotations

_WHERE = {
    "PursuitEvasionParallelEnv": "pewarp.interop.pettingzoo_env",
    "ParallelGameBatch": "pewarp.interop.pettingzoo_env",
    "parallel_env": "pewarp.interop.pettingzoo_env",
    "OneSideVectorEnv": "pewarp.interop.gym_vector",
}

__all__ = list(_WHERE)


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module 'pewarp.interop' has no attribute {name!r}")
    import importlib

    try:
        module = importlib.import_module(_WHERE[name])
    except ModuleNotFoundError as e:
        if e.name in ("pettingzoo", "gymnasium"):
            raise ModuleNotFoundError(f"pewarp.interop.{name} needs {e.name}: pip install -e \".[envs]\"",
                                      name=e.name) from e
        raise
    return getattr(module, name)
