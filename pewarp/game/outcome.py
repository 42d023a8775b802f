"""Who won a game: the side at fault loses (the fault rule, DESIGN.md), one definition for training and evaluation.

The pursuers win a capture and an end by the evader's fault (it left its keep-in zone, it crashed); the evader wins
a time-out and an end by the pursuers' fault (they collided with each other, one crashed). A pursuer within
d_safe_pe of the evader is both sides' fault: a draw, a win for neither. The step kernel tells that collision from
the pursuers' own by its ``hit`` output (``Game.hit``), so nothing here re-derives it from distances.
"""

from __future__ import annotations

import numpy as np

from pewarp.game.codes import CAPTURE, COLLISION, E_CRASH, KEEPIN, P_CRASH, TIMEOUT

PURSUER_WINS = (CAPTURE, KEEPIN, E_CRASH)
EVADER_WINS = (TIMEOUT, COLLISION, P_CRASH)  # a collision with the evader (hit) is a draw instead
PURSUER, EVADER, DRAW, UNRATED = 1, 0, 2, -1


def outcomes(cause, hit=None) -> np.ndarray:
    """Per game: PURSUER (1) where the pursuers won, EVADER (0) where the evader won, DRAW (2) where a pursuer hit
    the evader (``hit`` nonzero, the kernel's flag; without it no draws), UNRATED (-1) where the game did not end."""
    c = np.asarray(cause)
    out = np.full(c.shape, UNRATED, dtype=np.int64)
    out[np.isin(c, PURSUER_WINS)] = PURSUER
    out[np.isin(c, EVADER_WINS)] = EVADER
    if hit is not None:
        out[(c == COLLISION) & (np.asarray(hit) != 0)] = DRAW
    return out


def side_win_rate(o: np.ndarray, side: str) -> float:
    """The fraction of the rated games of ``outcomes`` ``o`` that ``side`` won (draws are wins for neither)."""
    rated = o != UNRATED
    if not rated.any():
        return float("nan")
    return float((o[rated] == (PURSUER if side == "pursuer" else EVADER)).mean())
