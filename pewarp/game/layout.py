"""The observation layout: one table of what every column of a policy or critic observation row is.

The Warp kernel writes the observations column by column by hand (``obs_value`` in ``pewarp/game/kernels.py``);
everything else that sizes, names, reads or builds observations takes the columns from this table:

* the sizes of the observation buffers (``pewarp.game.kernels.obs_dims`` / ``obs_dims_of``);
* the columns of an exported policy's contract (``pewarp.inference.observation_layout``, hence ``layout_hash``);
* NumPy observations built outside the training stack (``pewarp.inference.build_observation``);
* the scripted opponents' named views (``pewarp.opponents.common._Layout``);
* the float64 reference (``pewarp.reference.reference_observations``: the column order from here, the values
  computed there) and the torch twin of the orbital game (``pewarp.torch_step``).

``tests/test_layout.py`` holds the kernel to this table column by column. Plain Python: no Warp, no torch, no
NumPy (the domain's rules, ``pewarp.dynamics.get_rules``, are NumPy-only and read only for ``columns``).

A row (both sides, every domain), in ``TABLE`` order:

1. per pursuer slot k = 0..n-1 (``PER_PURSUER`` blocks, interleaved per slot): that pursuer's position and
   velocity minus the evader's. The slot order is the side's (``slot_agents``): a pursuer's row lists itself
   first (k = 0), then the other pursuers in cyclic order, pursuer (i + k) mod n; the evader's row lists
   pursuers 0..n-1;
2. per game: the evader's keep-in offset, the evader's velocity, the time left, the cone's L and theta, the
   cone axis;
3. per observing agent: its own arena offset where the domain is ``BOUNDED``; the vector to the nearest
   obstacle surface and its distance where the task has obstacles;
4. critic rows only (after the policy columns): the evader's position and the reward's prediction horizon t_p.

Each column's value is ``(raw - offset) / scale``, then ``min(., clip_max)`` where a clip is given, with raw in
the domain's kernel units.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

OBSTACLE_DIST_CLIP = 10.0
"""The obstacle distance column's clip (in pos_scale units): far obstacles all read the same."""
TP_SCALE_DECISIONS = 10.0
"""The prediction horizon column's scale, in decision intervals: t_p / (10 T_d)."""

VERSION = 2
"""Version of this layout (``pewarp.inference.LAYOUT_VERSION``, written into every exported contract): bump it
whenever a column changes its meaning, order, unit or scale."""

SIDES = ("pursuer", "evader")
DOMAIN_UNITS = ("distance", "velocity", "time")
"""Unit keys that name a quantity; the column's unit is the domain's (``UNITS`` of ``pewarp.dynamics.NAME``).
Any other ``Block.unit`` (``"1"``, ``"rad"``) is the unit itself."""


@dataclass(frozen=True)
class Block:
    """A run of columns that share a meaning, a unit and a scale.

    ``axes``: the components ("xyz"), or "" for a single column. ``unit``: a key of ``DOMAIN_UNITS`` or a literal
    unit. ``scale``: what the raw quantity is divided by: ``"pos_scale"``, ``"vel_scale"`` (the game's), ``"keepin"``
    (the domain's ``keepin_scale`` per axis), ``"one"`` (1.0) or ``"tp_scale"`` (10 decision intervals).
    ``offset``: the domain's keep-in centre is subtracted first where it has one (``keepin_scale``). ``name`` and
    ``description``: templates of ``str.format`` with ``c`` (the component), ``who`` / ``what`` (a pursuer slot's
    name and meaning, ``slot_names``), ``keepin`` (the domain's ``keepin_description(c)``) and ``axis`` (its
    ``AXIS_DESCRIPTION``). ``per_pursuer``: repeated for every pursuer slot; ``when``: present only where the
    domain is ``"bounded"`` or the task has ``"obstacles"``; ``critic``: only in critic rows.
    """

    key: str
    axes: str
    unit: str
    scale: str
    name: str
    description: str
    offset: bool = False
    clip_max: float | None = None
    per_pursuer: bool = False
    when: str | None = None
    critic: bool = False

    @property
    def width(self) -> int:
        return len(self.axes) or 1

    @property
    def components(self) -> tuple[str, ...]:
        """The component label of each column ("" for a single column)."""
        return tuple(self.axes) or ("",)


TABLE: tuple[Block, ...] = (
    Block("rel_pos", "xyz", "distance", "pos_scale", "{who}_rel_pos_{c}", "{what} position minus the evader's, {c}",
          per_pursuer=True),
    Block("rel_vel", "xyz", "velocity", "vel_scale", "{who}_rel_vel_{c}", "{what} velocity minus the evader's, {c}",
          per_pursuer=True),
    Block("keepin_offset", "xyz", "distance", "keepin", "evader_keepin_offset_{c}", "{keepin}", offset=True),
    Block("evader_vel", "xyz", "velocity", "vel_scale", "evader_vel_{c}", "evader velocity, {c}"),
    Block("time_left", "", "1", "one", "time_left",
          "(horizon_steps - step) / horizon_steps, step = decisions played in this game"),
    Block("cone_L", "", "distance", "pos_scale", "cone_L", "capture cone generatrix length L (curriculum)"),
    Block("cone_theta", "", "rad", "one", "cone_theta", "capture cone half-angle theta (curriculum)"),
    Block("cone_axis", "xyz", "1", "one", "cone_axis_{c}", "{axis}, {c}"),
    Block("own_offset", "xyz", "distance", "keepin", "self_arena_offset_{c}",
          "this agent's position minus the arena centre, {c}, over the arena half extent", offset=True,
          when="bounded"),
    Block("obstacle_vec", "xyz", "distance", "pos_scale", "obstacle_vec_{c}",
          "vector from this agent to the nearest obstacle surface, {c}", when="obstacles"),
    Block("obstacle_dist", "", "distance", "pos_scale", "obstacle_dist",
          "signed distance to the nearest obstacle surface (1000 if none)", clip_max=OBSTACLE_DIST_CLIP, when="obstacles"),
    Block("evader_pos", "xyz", "distance", "pos_scale", "evader_pos_{c}",
          "evader position, {c} (critic only)", critic=True),
    Block("prediction_horizon", "", "time", "tp_scale", "prediction_horizon",
          "the prediction reward's horizon t_p over 10 decision intervals (curriculum; critic only)", critic=True),
)
"""The blocks of a critic row in order (a policy row is its non-critic part): per-pursuer blocks first, critic
blocks last."""

BLOCKS = {b.key: b for b in TABLE}


def slot_names(side: str, k: int) -> tuple[str, str]:
    """(name prefix, meaning) of pursuer slot k in a row of ``side``."""
    if side == "evader":
        return f"pursuer{k}", f"pursuer {k}"
    if k == 0:
        return "self", "this pursuer"
    return f"mate{k}", f"pursuer (i+{k}) mod n (i: this pursuer)"


@dataclass(frozen=True)
class Span:
    """A block placed in a row: its columns ``start .. stop - 1``; ``slot``: the pursuer slot of a per-pursuer
    block (None otherwise)."""

    block: Block
    start: int
    slot: int | None = None

    @property
    def key(self) -> str:
        return self.block.key

    @property
    def width(self) -> int:
        return self.block.width

    @property
    def stop(self) -> int:
        return self.start + self.block.width

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


class ObservationLayout:
    """``TABLE`` placed for n pursuers, with or without obstacles and the domain's arena (``for_sizes``).

    ``spans``: every block of a critic row in order (the policy row is the first ``policy_dim`` columns);
    ``per_pursuer``: the blocks of one pursuer slot, ``slot_width`` columns, ``slots`` the columns of all n slots
    (the start of every row); ``shared``: the policy blocks after the slots; ``critic_blocks``: the critic's extra
    blocks; ``dims``: (policy, critic extra, critic) widths.
    """

    def __init__(self, num_pursuers: int, num_obstacles: int = 0, bounded: bool = False):
        self.num_pursuers, self.num_obstacles, self.bounded = int(num_pursuers), int(num_obstacles), bool(bounded)
        present = [b for b in TABLE if self._present(b)]
        per = tuple(b for b in present if b.per_pursuer)
        shared = tuple(b for b in present if not b.per_pursuer and not b.critic)
        critic = tuple(b for b in present if b.critic)
        if tuple(present) != per + shared + critic:
            raise AssertionError("TABLE must list the per-pursuer blocks first and the critic's blocks last")
        spans, c = [], 0
        for k in range(self.num_pursuers):
            for b in per:
                spans.append(Span(b, c, k))
                c += b.width
        for b in shared + critic:
            spans.append(Span(b, c))
            c += b.width
        self.spans: tuple[Span, ...] = tuple(spans)
        self.per_pursuer, self.shared, self.critic_blocks = per, shared, critic
        self.slot_width = sum(b.width for b in per)
        self.slots = slice(0, self.num_pursuers * self.slot_width)
        self.critic_dim = c
        self.critic_extra = sum(b.width for b in critic)
        self.policy_dim = c - self.critic_extra
        self._by = {(s.key, s.slot): s for s in self.spans}

    def _present(self, b: Block) -> bool:
        if b.when == "bounded":
            return self.bounded
        if b.when == "obstacles":
            return self.num_obstacles > 0
        return True

    def __repr__(self) -> str:
        return (f"ObservationLayout(num_pursuers={self.num_pursuers}, num_obstacles={self.num_obstacles}, "
                f"bounded={self.bounded}: {self.policy_dim} policy + {self.critic_extra} critic columns)")

    @property
    def dims(self) -> tuple[int, int, int]:
        """(policy, critic extra, total critic) widths; the same for both sides."""
        return self.policy_dim, self.critic_extra, self.critic_dim

    # ------------------------------------------------------------------ where a block is
    def has(self, key: str) -> bool:
        """Whether the block is in this layout's rows (``own_offset`` and the obstacle blocks may not be)."""
        return any(s.key == key for s in self.spans)

    def span(self, key: str, slot: int | None = None) -> Span:
        """The placed block ``key`` (of pursuer slot ``slot`` for a per-pursuer block)."""
        if key in BLOCKS and BLOCKS[key].per_pursuer and slot is None:
            raise KeyError(f"block '{key}' is per pursuer: pass its slot (0..{self.num_pursuers - 1})")
        try:
            return self._by[(key, slot)]
        except KeyError:
            raise KeyError(f"no block '{key}'{'' if slot is None else f' of slot {slot}'} in {self!r}; blocks: "
                           f"{', '.join(dict.fromkeys(s.key for s in self.spans))}") from None

    def slice(self, key: str, slot: int | None = None) -> slice:
        """The columns of block ``key``."""
        return self.span(key, slot).slice

    def start(self, key: str, slot: int | None = None) -> int:
        """The first (for a one-column block: the) column of block ``key``."""
        return self.span(key, slot).start

    # ------------------------------------------------------------------ rows
    def row_agents(self, side: str) -> tuple[int, ...]:
        """The agent each row of one game observes for (rows g * len + r): pursuers 0..n-1, or the evader n."""
        _check_side(side)
        n = self.num_pursuers
        return tuple(range(n)) if side == "pursuer" else (n,)

    def slot_agents(self, side: str) -> tuple[tuple[int, ...], ...]:
        """Per row of one game (``row_agents``), the pursuer in each slot k: (i + k) mod n for pursuer i's row
        (itself first, then the others cyclically), k for the evader's row."""
        _check_side(side)
        n = self.num_pursuers
        if side == "pursuer":
            return tuple(tuple((i + k) % n for k in range(n)) for i in range(n))
        return (tuple(range(n)),)

    # ------------------------------------------------------------------ what the columns are
    def names(self, side: str, critic: bool = False) -> list[str]:
        """The column names of one side's policy row (with ``critic``: of its critic row)."""
        _check_side(side)
        out = []
        for s in self._spans(critic):
            who = slot_names(side, s.slot)[0] if s.slot is not None else ""
            out += [s.block.name.format(c=c, who=who) for c in s.block.components]
        return out

    def columns(self, side: str, game: dict, rules=None, critic: bool = False) -> list[dict]:
        """One side's policy columns (with ``critic``: its critic columns), each a dict ``index``, ``name``, ``unit``
        (of the raw quantity), ``scale``, ``description`` and, where given, ``offset`` and ``clip_max``: the
        ``observation.columns`` of an exported contract (``pewarp.inference.observation_layout``).

        ``game``: a contract's game section (``pewarp.export.game_section``); ``rules``: its domain's host-side
        rules (``pewarp.dynamics.get_rules(game["domain"])`` when not given)."""
        _check_side(side)
        if rules is None:
            from pewarp.dynamics import get_rules

            rules = get_rules(game["domain"])
        cols: list[dict] = []
        for s in self._spans(critic):
            b = s.block
            who, what = slot_names(side, s.slot) if s.slot is not None else ("", "")
            unit = rules.UNITS[b.unit] if b.unit in DOMAIN_UNITS else b.unit
            scale, centre = _scales(b, game, rules)
            for i, c in enumerate(b.components):
                col = {"index": len(cols), "name": b.name.format(c=c, who=who), "unit": unit, "scale": scale[i],
                       "description": b.description.format(c=c, who=who, what=what, axis=rules.AXIS_DESCRIPTION,
                                                           keepin=rules.keepin_description(c))}
                if b.offset and centre is not None:
                    col["offset"] = centre[i]
                if b.clip_max is not None:
                    col["clip_max"] = b.clip_max
                cols.append(col)
        return cols

    def _spans(self, critic: bool) -> tuple[Span, ...]:
        return self.spans if critic else tuple(s for s in self.spans if not s.block.critic)


def _check_side(side: str) -> None:
    if side not in SIDES:
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")


def _scales(b: Block, game: dict, rules) -> tuple[list[float], list[float] | None]:
    """Per column of block ``b``, its scale; and the keep-in centre (None: none) for an ``offset`` block."""
    if b.scale == "keepin":
        scale, centre = rules.keepin_scale(game)
        return list(scale), centre
    value = {"pos_scale": lambda: float(game["pos_scale"]), "vel_scale": lambda: float(game["vel_scale"]),
             "one": lambda: 1.0, "tp_scale": lambda: TP_SCALE_DECISIONS * float(game["decision_interval"])}[b.scale]()
    return [value] * b.width, None


@functools.lru_cache(maxsize=None)
def _placed(num_pursuers: int, num_obstacles: int, bounded: bool) -> ObservationLayout:
    return ObservationLayout(num_pursuers, num_obstacles, bounded)


def for_sizes(num_pursuers: int, num_obstacles: int = 0, bounded: bool = False) -> ObservationLayout:
    """The layout of n pursuers and ``num_obstacles`` obstacles; ``bounded``: the domain's ``BOUNDED`` (every agent
    is confined to the arena, so each row also observes its own offset in it). Cached: do not modify it."""
    return _placed(int(num_pursuers), max(int(num_obstacles), 0), bool(bounded))


def slot_offset(key: str) -> int:
    """Where a per-pursuer block starts within its slot (read from a placed layout)."""
    return for_sizes(1).start(key, 0)


def shared_offset(key: str) -> int:
    """Where a block that every row has (neither per pursuer, conditional nor critic-only) starts after the pursuer
    slots; ``"end"``: where those blocks end and the conditional ones begin (read from a placed layout)."""
    lay = for_sizes(1)
    return (lay.policy_dim if key == "end" else lay.start(key)) - lay.slot_width


def for_game(game: dict) -> ObservationLayout:
    """The layout of a contract's game section (``pewarp.export.game_section``)."""
    return for_sizes(game["num_pursuers"], game["num_obstacles"], game["own_offset"])


def for_config(cfg: dict) -> ObservationLayout:
    """The layout of a task config."""
    from pewarp.dynamics import get_rules

    return for_sizes(cfg["game"]["num_pursuers"], cfg["obstacles"]["count"], get_rules(cfg["domain"]).BOUNDED)


__all__ = ["BLOCKS", "Block", "DOMAIN_UNITS", "ObservationLayout", "SIDES", "Span", "TABLE", "VERSION", "for_config",
           "for_game", "for_sizes", "slot_names"]
