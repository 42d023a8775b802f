"""A held-out gauntlet: a fixed set of opponents, named in a file, that no training run ever plays.

A policy's success against the opponents it trained with says little about its strength: it may beat exactly those.
The gauntlet is the test set. Its file (``tasks/gauntlet/<task>.yaml``) names each member once:

* ``ref: "ref:NAME(key=value,...)*K"``: a scripted law with parameters other than the training anchors' (the anchors
  are the plain ``ref:idle``, ``ref:flee`` and ``ref:guidance``, which a gauntlet may not list), or a weakened one;
* ``run: NAME``: a trained run, a folder under the runs root (``train/reproduce.py`` trains them: other seeds of the
  recipe, plain PPO, SAC). A run is two members, its pursuers and its evader, unless ``sides`` says otherwise.

How training and testing stay apart: a training run's opponents are its own pool (snapshots of its own learners and
exploiters) and the anchors at their default parameters, and nothing else; no training code reads a gauntlet file.
A candidate that is itself a member (the same run folder) is refused, so a run is never scored against itself.

``evaluate_gauntlet`` plays every candidate against every member of the other side on the evaluation's fixed
scenarios (final cone, mean actions) and reports per candidate its win rate against each member (the league's rule:
the side not at fault wins), the mean over the members and the worst case, with the member that gives it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import yaml

from pewarp import evaluate as E
from pewarp.config import ConfigError
from pewarp.exploit import side_win_rate
from pewarp.game.layout import SIDES
from pewarp.league import reference_sides
from pewarp.opponents import reference_spec
from pewarp.tables import md_table, pct

ANCHORS = ("ref:idle", "ref:flee", "ref:guidance")
"""The training anchors, as the runner plays them: a gauntlet member may not be one of them."""
_MEMBER_KEYS = {"name", "ref", "run", "sides", "note"}


@dataclass
class Member:
    name: str
    side: str
    spec: str  # ref:... or the run's folder (resolved against the runs root)
    run: str | None  # the run's name, for a learned member
    note: str


@dataclass
class Gauntlet:
    task: str
    path: str
    members: list[Member]
    description: str = ""

    def of(self, side: str) -> list[Member]:
        return [m for m in self.members if m.side == side]

    def runs(self) -> list[str]:
        """The run names the gauntlet needs (each once)."""
        return sorted({m.run for m in self.members if m.run is not None})


def load_gauntlet(path: str, runs_root: str | None = None) -> Gauntlet:
    """Read and check a gauntlet file; learned members' specs are ``runs_root/NAME`` (not checked to exist here)."""
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"{path}: cannot read the gauntlet file: {e}") from None
    if not isinstance(data, dict) or not isinstance(data.get("task"), str) or not isinstance(data.get("members"), list):
        raise ConfigError(f"{path}: a gauntlet file is a mapping with 'task' (a task name) and 'members' (a list)")
    unknown = set(data) - {"task", "members", "description"}
    if unknown:
        raise ConfigError(f"{path}: unknown key '{sorted(unknown)[0]}' (valid: task, description, members)")
    members, names = [], set()
    for i, m in enumerate(data["members"]):
        where = f"{path}: member {i}"
        if not isinstance(m, dict) or not isinstance(m.get("name"), str):
            raise ConfigError(f"{where}: expected a mapping with a 'name'")
        where = f"{path}: member '{m['name']}'"
        bad = set(m) - _MEMBER_KEYS
        if bad:
            raise ConfigError(f"{where}: unknown key '{sorted(bad)[0]}' (valid: {', '.join(sorted(_MEMBER_KEYS))})")
        if m["name"] in names:
            raise ConfigError(f"{where}: the name appears twice")
        names.add(m["name"])
        if ("ref" in m) == ("run" in m):
            raise ConfigError(f"{where}: give exactly one of 'ref' (a scripted law) or 'run' (a trained run)")
        note = str(m.get("note", ""))
        if "ref" in m:
            spec = str(m["ref"]).replace(" ", "")
            try:
                name, _, _ = reference_spec(spec)
            except ValueError as e:
                raise ConfigError(f"{where}: {e}") from None
            if spec in ANCHORS:
                raise ConfigError(f"{where}: {spec} is a training anchor; a gauntlet holds opponents no run trains "
                                  "against (give the law other parameters or a scale)")

            sides = m.get("sides", list(reference_sides(name)))
            run = None
        else:
            run = str(m["run"])
            if os.sep in run or run in ("", ".", ".."):
                raise ConfigError(f"{where}: 'run' is a run's folder name under the runs root, got {run!r}")
            spec = os.path.join(runs_root, run) if runs_root else run
            sides = m.get("sides", list(SIDES))
        if not isinstance(sides, list) or not sides or any(s not in SIDES for s in sides):
            raise ConfigError(f"{where}: 'sides' must be a list of {', '.join(SIDES)}")
        for s in sides:
            members.append(Member(m["name"], s, spec, run, note))
    if not members:
        raise ConfigError(f"{path}: the gauntlet has no members")
    return Gauntlet(data["task"], path, members, str(data.get("description", "")))


def same_run(a: str, b: str) -> bool:
    """Whether two policy specs are the same run (a run folder or its checkpoint.pt)."""
    def norm(p):
        p = os.path.abspath(p)
        return os.path.dirname(p) if os.path.basename(p) == "checkpoint.pt" else p

    return not a.startswith("ref:") and not b.startswith("ref:") and norm(a) == norm(b)


def evaluate_gauntlet(cfg: dict, gauntlet: Gauntlet, candidates: dict[str, list], num_games=None, seed=None,
                      device: str = "cpu") -> dict:
    """Every candidate (``candidates[side]``: ``pewarp.evaluate.PolicySpec`` of that side) against every member of the
    other side. Returns ``{side: [{"label", "source", "vs": {member: win rate}, "mean", "worst", "worst_member",
    "success": {member: capture rate}}]}``; the win rate is the candidate side's, by the league's rule."""
    if gauntlet.task != cfg["task"]:
        raise ConfigError(f"{gauntlet.path}: a gauntlet of task '{gauntlet.task}', the evaluation task is "
                          f"'{cfg['task']}'")
    out: dict = {}
    opp_cache: dict = {}
    for side, specs in candidates.items():
        members = gauntlet.of("evader" if side == "pursuer" else "pursuer")
        rows = []
        for cand in specs:
            for m in members:
                if same_run(cand.source, m.spec):
                    raise ConfigError(f"{gauntlet.path}: candidate {cand.source} is the gauntlet's member "
                                      f"'{m.name}': a run is never scored against itself")
            vs, succ = {}, {}
            for m in members:
                key = (m.spec, m.side)
                if key not in opp_cache:
                    opp_cache[key] = E.load_policy(m.spec, m.side, cfg, device, label=m.name)
                opp = opp_cache[key]
                p, e = (cand, opp) if side == "pursuer" else (opp, cand)
                res = E.evaluate(cfg, p, e, num_games=num_games, seed=seed, device=device)
                vs[m.name] = side_win_rate(res, side)
                succ[m.name] = res.summary["success_rate"]
            worst = min(vs, key=vs.get) if vs else None
            rows.append({"label": cand.label, "source": cand.source, "vs": vs, "success": succ,
                         "mean": sum(vs.values()) / len(vs) if vs else float("nan"),
                         "worst": vs[worst] if worst else float("nan"), "worst_member": worst})
        out[side] = rows
    return out


def markdown(gauntlet: Gauntlet, result: dict) -> list[str]:
    """The gauntlet section of a report: one table per side of candidates."""
    md = ["## Held-out gauntlet", "",
          f"Every candidate against every member of the other side of the gauntlet `{gauntlet.path}` (opponents no "
          "training run plays: other seeds, other methods, scripted laws with other parameters); the candidate's win "
          "rate by the league's rule (the side not at fault wins), its mean over the members and its worst case.",
          ""]
    notes = {m.name: m.note for m in gauntlet.members}
    for side, rows in result.items():
        if not rows:
            continue
        names = list(rows[0]["vs"])
        md += [f"### {side.capitalize()}s against the gauntlet's {'evaders' if side == 'pursuer' else 'pursuers'}",
               "", md_table([side] + [f"`{n}`" for n in names] + ["mean", "worst (member)"],
                            [[r["label"]] + [pct(r["vs"][n]) for n in names]
                             + [pct(r["mean"]), f"{pct(r['worst'])} (`{r['worst_member']}`)"] for r in rows]), ""]
    md += ["Members:", ""] + [f"- `{n}`: {t}" for n, t in notes.items() if t] + [""]
    return md
