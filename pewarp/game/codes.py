"""The codes the game kernels write and every reader shares: why a game ended (``Game.cause``, also the index of its
counter in ``Game.stats``), the further statistics slots, and the reward terms' slots (``Game.terms``)."""

# Causes of a game end (``Game.cause``), also the indices of their counters in ``Game.stats``.
NONE = 0
CAPTURE = 1
TIMEOUT = 2
KEEPIN = 3  # the evader left its keep-in zone (orbit) or arena (drone): the evader loses
COLLISION = 4  # a safety distance was violated: the pursuers lose
P_CRASH = 5  # a pursuer touched an obstacle or the ground / left the arena: the pursuers lose
E_CRASH = 6  # the evader touched an obstacle or the ground: the evader loses
CAUSES = ("none", "capture", "timeout", "keepin", "collision", "pursuer_crash", "evader_crash")

# Further statistics slots (float64 sums), after the cause counters at 1..6; slot 0 counts games ended.
ST_GAMES = 0
ST_CAPTURE_TIME = 7  # sum of capture times [s] over captured games
ST_DV_P_CAPTURED = 8  # sum of the pursuer team's delta-v [m/s] over captured games (spec.delta_v_mps_per_control)
ST_DV_P = 9  # sum of the pursuer team's delta-v [m/s] over all ended games
ST_DV_E = 10  # sum of the evader's delta-v [m/s] over all ended games
ST_BAD_ACTIONS = 11  # actions with a NaN or inf component, replaced by zero
ST_STEPS = 12  # sum of game lengths [decisions] over ended games
ST_FINAL_DIST = 13  # sum over ended games of the best pursuer's final distance [kernel units]
NUM_STATS = 16

# Reward terms per agent (``Game.terms[g, a, slot]``): weighted contributions that sum to the agent's reward.
R_PRED = 0  # prediction: a pursuer's shaped reward of its predicted relative position; the evader pays the best
R_TERM = 1  # terminal: capture, time-out or fault (the fault rule, ``terminal_terms``); zero while a game goes on
R_EFF = 2  # efficiency: -(beta |u|^2 + beta_fuel |u|, the fuel a pursuer's only) of the agent's own control (terms.efficiency)
R_OBS = 3  # obstacle: -c exp(-d / scale) of the distance d to the nearest obstacle surface; zero without obstacles
R_SEP = 4  # separation: a pursuer's -c min(1, (R - d) / (R - d_safe_pp))^2 per teammate at d < R; zero for the evader
R_CLR = 5  # clearance: a pursuer's -c min(1, (R - m) / R)^2 at a margin m < R from the arena's faces; zero for the evader
NUM_TERMS = 6
TERMS = ("prediction", "terminal", "efficiency", "obstacle", "separation", "clearance")  # the names of the slots, in slot order
