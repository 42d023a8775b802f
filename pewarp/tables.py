"""Markdown for the reports: percentages, numbers, a table, and the evaluation summary's row and columns."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pewarp.dynamics import get_rules

if TYPE_CHECKING:
    from pewarp.league import LeagueResult


def pct(x: float) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.1f}%"


def num(x: float, fmt: str = "{:,.1f}") -> str:
    return "n/a" if x is None or not math.isfinite(x) else fmt.format(x)


def summary_row(s: dict) -> list[str]:
    return [pct(s["success_rate"]), f"[{pct(s['ci_low'])}, {pct(s['ci_high'])}]", num(s["capture_time"], "{:,.0f}"),
            num(s["dv_pursuers"], "{:,.2f}"), pct(s["rate_collision"]), pct(s["rate_keepin"]), pct(s["rate_timeout"]),
            pct(s["rate_pursuer_crash"]), pct(s["rate_evader_crash"]), num(s["final_distance"])]


def summary_head(cfg: dict) -> list[str]:
    """Columns of ``summary_row``; the final distance is the best pursuer's at each game's end, averaged over all
    games, in the domain's distance unit (orbit km, drone m)."""
    unit = get_rules(cfg["domain"]).UNITS["distance"]
    return ["success", "95% CI (Wilson)", "capture time [s]", "pursuers' dv [m/s]", "collision", "keep-in",
            "time-out", "pursuer crash", "evader crash", f"final distance [{unit}]"]


def md_table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def rating_rows(result: LeagueResult) -> list[list[str]]:
    """Rows of the rating table, best ordinal first within each side."""
    rows = []
    for side in ("pursuer", "evader"):
        items = sorted(((k, r) for k, r in result.ratings.items() if k[1] == side), key=lambda kr: -kr[1]["ordinal"])
        for rank, ((name, _), r) in enumerate(items, 1):
            rows.append([side, str(rank), f"`{name}`", "reference (fixed anchor)" if r["anchor"] else "learned",
                         f"{r['mu']:.2f}", f"{r['sigma']:.2f}", f"{r['ordinal']:.2f}", str(r["games"]),
                         pct(r["win_rate"])])
    return rows


RATING_HEAD = ["side", "rank", "player", "kind", "mu", "sigma", "mu - 3 sigma", "games", "win rate"]
