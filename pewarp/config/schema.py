"""The schema of a task config: the shared sections (every key, its type, range, default and reason) and,
through ``SCHEMA``, each known domain's own section; the named bundles (ablations) and the keys retired or
added since runs were made."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


from pewarp.dynamics import DOMAINS, domains, get_rules
from pewarp.fields import F


class ConfigError(ValueError):
    """A task configuration is invalid; the message names the key and the file."""


_SHARED: dict[str, Any] = {
    "task": F("str", None, doc="task name, equal to the file name"),
    "domain": F("str", None, choices=DOMAINS,  # a live view: domains registered later are valid too
               doc="dynamics module (built in, or registered with pewarp.dynamics.register_domain)"),
    "description": F("str", ""),
    "seed": F("int", 0, 0, 2**31 - 1),
    "game": {
        "num_pursuers": F("int", 2, 1, 7),
        "decision_interval": F("float", 600.0, 1e-3, 1e5, doc="T_d [s]"),
        "substeps": F("int", 10, 1, 1000, doc="integration substeps per decision"),
        "horizon": F("float", 60000.0, 1e-3, 1e8, doc="t_f [s]"),
        "pursuer_u_max": F("float", 2.0, 1e-9, 1e6, doc="orbit: dv_max [m/s per decision]; drone: a_max [m/s^2]"),
        "evader_u_max": F("float", 2.0, 1e-9, 1e6),
        "perturbation": F("float", 0.0, 0.0, 10.0, doc="sigma_a as a fraction of the pursuers' authority"),
        "d_safe_pp": F("float", 1.0, 0.0, 1e6),
        "d_safe_pe": F("float", 1.0, 0.0, 1e6),
        "safety_filter": F("bool", False, doc="the pursuers' commands pass a safety filter before they are applied: each "
                           "command loses what would take a pursuer towards the evader's or a teammate's safety sphere, an "
                           "obstacle or the arena's faces faster than braking at safety_brake_frac of the authority can stop "
                           "safety_margin short of it (acceleration control only)"),
        "safety_brake_frac": F("float", 0.5, 0.01, 1.0, doc="the safety filter's braking, a fraction of pursuer_u_max"),
        "safety_margin": F("float", 1.0, 0.0, 1e6, doc="the safety filter's stopping margin, in the game's distance unit"),
        "safety_evader_motion": F("str", "full", choices=("full", "receding"),
                                  doc="the evader's velocity the filter credits: full, or receding (only its motion away "
                                      "from the pursuer: an evader flying at a pursuer does not push it back, and ramming "
                                      "is its own fault)"),
        "capture_rule": F("str", "any", choices=("any", "all")),
        "cone_axis": F("vec3", [1.0, 0.0, 0.0], doc="unit axis in the evader frame (drone: fallback axis)"),
        "pos_scale": F("float", 100.0, 1e-9, 1e9, doc="observation scale of positions"),
        "vel_scale": F("float", 0.01, 1e-12, 1e9, doc="observation scale of velocities"),
    },
    "init": {
        "evader": F("vec3", [80.0, 70.0, 150.0]),
        "evader_jitter": F("range2", [0.0, 0.0], 0.0, 1e9, doc="shell radii of the evader's start"),
        "pursuers": F("vec3s", [[0.0, 0.0, 0.0]], doc="nominal start of each pursuer (offsets if relative)"),
        "pursuer_shell": F("range2", [80.0, 120.0], 0.0, 1e9, doc="shell radii around the nominal start"),
        "pursuers_relative_to_evader": F("bool", True),
    },
    "obstacles": {
        "count": F("int", 0, 0, 64),
        "radius": F("range2", [4.0, 8.0], 0.0, 1e9),
        "region_lo": F("vec3", [0.0, 0.0, 0.0]),
        "region_hi": F("vec3", [0.0, 0.0, 0.0]),
        "clearance": F("float", 2.0, 0.0, 1e9, doc="minimum gap to every start position"),
        "c": F("float", 1.0, 0.0, 1e6, doc="R_obstacle = -c exp(-d_obs / scale)"),
        "scale": F("float", 1.0, 1e-9, 1e9),
    },
    "rewards": {
        "lambda_pred": F("float", 1.0, 0.0, 1e6),
        "lambda_term": F("float", 1.0, 0.0, 1e6),
        "lambda_eff": F("float", 1.0, 0.0, 1e6),
        "mu_pred": F("float", 1.0, 0.0, 1e6),
        "mu_term": F("float", 1.0, 0.0, 1e6),
        "mu_eff": F("float", 1.0, 0.0, 1e6),
        "wd_pred": F("float", 0.5, 0.0, 1e6),
        "wa_pred": F("float", 0.5, 0.0, 1e6),
        "k_L": F("float", 5.0, 0.0, 1e6),
        "k_theta": F("float", 5.0, 0.0, 1e6),
        "phi": F("float", 200.0, 0.0, 1e9),
        "psi": F("float", 100.0, 0.0, 1e9),
        "wd_term": F("float", 0.5, 0.0, 1e6),
        "wa_term": F("float", 0.5, 0.0, 1e6),
        "beta": F("float", 0.01, 0.0, 1e6, doc="R_efficiency's quadratic price, -beta |u|^2 per decision"),
        "beta_fuel": F("float", 0.0, 0.0, 1e6, doc="the pursuers' linear fuel price, -beta_fuel |u| per decision (|u| in m/s for the orbit, m/s^2 for the drone) added to their R_efficiency: the fuel itself, which small burns spend as large ones do. The evader is not charged, so that no attack on the pursuers is weakened by a price on its escape"),
        "crash_penalty": F("float", 200.0, 0.0, 1e9, doc="pursuers colliding with each other or crashing"),
        "pe_collision_penalty": F("float", 200.0, 0.0, 1e9, doc="a pursuer within d_safe_pe of the evader"),
        "terminal_error_max": F("float", 5.0, 0.0, 1e6, doc="the failure branch is -psi min(err, terminal_error_max): "
                                "a bound on the worst terminal value, which the fault rule needs"),
        "evader_fault_penalty": F("float", 0.0, 0.0, 1e9, doc="extra terminal penalty for the evader when it ends the "
                                  "game by its own fault (the pursuers' crash_penalty for the evader)"),
        "separation_c": F("float", 0.0, 0.0, 1e6, doc="R_separation: each pursuer pays separation_c min(1, (R - d) / "
                          "(R - d_safe_pp))^2 per decision for every teammate at a distance d below R = separation_range"),
        "separation_range": F("float", 0.0, 0.0, 1e9, doc="R of R_separation, in the game's distance unit (as "
                              "d_safe_pp); must exceed game.d_safe_pp when separation_c > 0"),
        "clearance_c": F("float", 0.0, 0.0, 1e6, doc="R_clearance: each pursuer pays clearance_c min(1, (R - m) / R)^2 "
                         "per decision at a margin m below R = clearance_range from the arena's faces and the ground"),
        "clearance_range": F("float", 0.0, 0.0, 1e9, doc="R of R_clearance, in the game's distance unit; must be > 0 "
                             "when clearance_c > 0"),
        "fuel_beyond_evader": F("bool", False, doc="the fuel price (beta_fuel) charges each pursuer only for the |u| "
                                "it burns beyond the evader's |u| in the same decision: a chase that the evader's burns "
                                "force is free, a transfer to a coasting evader pays in full"),
        "fuel_match": F("str", "decision", choices=("decision", "game"),
                        doc="what fuel_beyond_evader spares: 'decision', the evader's |u| of the same decision; 'game', "
                        "that and what of the evader's earlier burns the pursuer has not yet matched (its credit), so "
                        "that a burn answering an evader's earlier manoeuvre is free"),
        "fuel_cap": F("float", 0.0, 0.0, 1e9, doc="the fuel price (beta_fuel) charges each pursuer only for its "
                      "first fuel_cap m/s of delta-v in a game; beyond, burns are free, so that the price buys "
                      "cheap intercepts without making a long chase of an evader that runs dearer than giving it up. "
                      "0: no cap"),
        "failure_charge": F("bool", False, doc="every end but a capture charges each pursuer the efficiency cost it "
                            "forwent (its largest per decision less what it paid), compounded at its learner's 1 / gamma: "
                            "in discounted value a lost game then cost it full authority at every decision, so that no "
                            "chase's fuel (beta_fuel) can make giving up pay"),
        "capture_charge": F("bool", False, doc="a captured evader also pays its largest per-decision loss for every "
                            "decision the game had left, so that a later capture never costs it more than an earlier one"),
    },
    "curriculum": {
        "enabled": F("bool", True),
        "by": F("str", "iterations", choices=("iterations", "games"),
                doc="what moves the curriculum: the run's PPO iterations (until) or games ended (episodes)"),
        "until": F("float", 0.5, 1e-6, 1.0, doc="by iterations: fraction of the run's iterations at which the final "
                   "values are reached"),
        "episodes": F("int", 60000, 1, 10**12, doc="by games: N, games ended across the batch"),
        "L": F("pair", [100.0, 50.0], 1e-9, 1e9, doc="[initial, final] generatrix length"),
        "theta": F("pair", [60.0, 30.0], 1e-6, 180.0, doc="[deg]"),
        "tp": F("pair", [600.0, 1200.0], 0.0, 1e8, doc="[s]"),
        "obstacle_radius": F("pair", [1.0, 1.0], 1e-3, 1.0, doc="[initial, final] fraction of each obstacle's drawn "
                             "radius (obstacles.radius) at a game's start; evaluation uses the final one"),
    },
    "presets": F("presets", {}),
    "train": {
        "num_games": F("int", 512, 1, 1 << 24),
        "num_steps_per_env": F("int", 50, 1, 100000),
        "phases": F("int", 4, 1, 100000),
        "iterations": F("int", 10, 1, 10**7, doc="PPO iterations per self-play phase"),
        "save_interval": F("int", 5, 1, 10**7, doc="iterations between checkpoints inside a phase"),
        "algo": F("str", "ppo", choices=("ppo", "sac"),
                  doc="the learner of both sides: ppo (RSL-RL, the ppo: section) or sac (skrl's Soft Actor-Critic, "
                      "the sac: section; the paper's SAC baseline); the same self-play schedule either way"),
        "cuda": {  # what a CUDA device uses instead, unless the command line says otherwise; no default:
            # every task file states its GPU sizes, so a task never runs silently at another task's scale
            "num_games": F("int", None, 1, 1 << 24),
            "phases": F("int", None, 1, 100000),
            "iterations": F("int", None, 1, 10**7),
        },
    },
    "selfplay": {
        "mode": F("str", "alternating", choices=("alternating", "simultaneous")),
        "first_side": F("str", "pursuer", choices=("pursuer", "evader")),
        "latest_prob": F("float", 0.8, 0.0, 1.0, doc="probability of the opponent's latest snapshot"),
        "pool_size": F("int", 16, 1, 10000),
        "opponent_sampling": F("str", "latest", choices=("latest", "pfsp"),
                               doc="how an older snapshot is drawn when the latest is not (1 - latest_prob): latest: "
                               "uniformly; pfsp: prioritized fictitious self-play, in proportion to (1 - x)^2 with x "
                               "the learner's win rate against it (pewarp.selfplay.pool), so that the pool keeps "
                               "offering the opponents the learner still loses to instead of ones it beats anyway"),
        "opponent_actions": F("str", "stochastic", choices=("stochastic", "deterministic"),
                              doc="a frozen opponent samples its actions or plays its policy's mean"),
        "warmup_iterations": F("int", 0, 0, 10**7, doc="pursuer PPO iterations against the pursuer anchors alone, "
                               "before self-play (alternating mode)"),
        "imitation_iterations": F("int", 0, 0, 10**6, doc="rollouts of the imitation teacher cloned into the pursuers' "
                                  "actor and critic before the warm-up (pewarp.selfplay.imitation; PPO, alternating)"),
        "imitation_learning_rate": F("float", 1e-3, 1e-8, 1.0, doc="Adam step size of the imitation's regression "
                                     "(an optimizer of its own: PPO's starts fresh after it)"),
        "imitation_dagger_iterations": F("int", 0, 0, 10**7, doc="the first warm-up iterations after whose PPO update "
                                         "the actor is also regressed onto the teacher's actions at the rollout's "
                                         "own states (DAgger, pewarp.selfplay.imitation.dagger_step)"),
        "teacher_loss_coef": F("float", 0.0, 0.0, 1e4, doc="weight of the squared error between the pursuers' mean "
                               "action and the imitation teacher's action at the rollout's own states, added to "
                               "PPO's loss in every pursuer update (pewarp.selfplay.imitation.TeacherLoss)"),
        "teacher_loss_iterations": F("int", 0, 0, 10**7, doc="pursuer PPO iterations over which teacher_loss_coef "
                                     "fades linearly to zero; 0: held for the whole run"),
        "imitation_teacher": F("str", "guidance", doc="the scripted pursuer whose actions the imitation clones and "
                               "the teacher loss follows: a reference spec without the 'ref:' (guidance, pursuit, cw, "
                               "with parameters: cw(aim_by=team); pewarp.opponents.reference_spec)"),
        "pool_slots": F("int", 1, 1, 4096, doc="equal shares of a phase's games not played by an anchor, each played "
                        "by one pool snapshot: the latest main one owns round(latest_prob x slots) of them, older "
                        "snapshots (exploiters included) drawn by opponent_sampling the rest, all evaluated in one "
                        "batched call (pewarp.selfplay.stacked); 1: one snapshot per phase, the latest with "
                        "probability latest_prob"),
        "exploiter_iterations": F("int", 0, 0, 10**6, doc="PPO iterations of an exploiter phase: a fresh learner of an "
                                  "exploiter side trained against the other side's latest main policy alone, then "
                                  "added to its side's pool (pewarp.selfplay.schedule); 0: no exploiters"),
        "exploiter_sides": F("names", ["evader"], choices=("pursuer", "evader"),
                             doc="the sides that get exploiter phases (each against the other side's main policy)"),
        "exploiter_every": F("int", 1, 1, 10**6, doc="an exploiter phase after every this many phases of the side it "
                             "exploits (the warm-up counts as the pursuers')"),
        "exploiter_init": F("str", "fresh", choices=("fresh", "main"),
                            doc="an exploiter starts from fresh weights (as a best response of train/eval.py --exploit "
                            "does) or from a copy of its side's main learner"),
        "anchor_prob": F("float", 0.0, 0.0, 1.0, doc="fraction of a phase's games in which the learner faces a "
                         "scripted anchor instead of the pool snapshot (alternating mode)"),
        "pursuer_anchors": F("laws", ["idle", "flee"], choices=("idle", "flee", "charge"),
                             doc="scripted evaders the pursuers train against, in equal shares: reference specs "
                             "without 'ref:' (idle, flee, charge, or with parameters: flee(margin=0.3))"),
        "evader_anchors": F("laws", ["guidance"], choices=("guidance", "idle"),
                            doc="scripted pursuers the evader trains against, in equal shares (guidance, idle, or "
                            "with parameters: guidance(mates=true))"),
    },
    "ppo": {
        "learning_rate": F("float", 1e-4, 1e-8, 1.0),
        "gamma": F("float", 0.99, 0.0, 1.0),
        "lam": F("float", 0.95, 0.0, 1.0),
        "clip_param": F("float", 0.2, 0.0, 10.0),
        "num_learning_epochs": F("int", 10, 1, 1000),
        "num_mini_batches": F("int", 4, 1, 100000),
        "entropy_coef": F("float", 0.0, 0.0, 10.0),
        "value_loss_coef": F("float", 1.0, 0.0, 100.0),
        "max_grad_norm": F("float", 1.0, 0.0, 1e6),
        "schedule": F("str", "fixed", choices=("fixed", "adaptive")),
        "desired_kl": F("float", 0.01, 0.0, 10.0),
        "use_clipped_value_loss": F("bool", True, doc="RSL-RL's value clipping: the critic moves at most clip_param per update"),
        "reward_scale": F("float", 1.0, 1e-9, 1e9, doc="factor on the rewards the learners see (logs stay in game units)"),
    },
    "sac": {  # train.algo: sac. skrl's SAC (pewarp/rl/sac.py); the networks are the policy: section's
        "actor_learning_rate": F("float", 3e-4, 1e-8, 1.0, doc="Adam step size of the actor; 3e-4 is SAC's published "
                                 "setting (Haarnoja et al. 2018, Table 1) and skrl's examples'"),
        "critic_learning_rate": F("float", 3e-4, 1e-8, 1.0, doc="Adam step size of the twin Q critics; 3e-4 as above"),
        "alpha_learning_rate": F("float", 3e-4, 1e-8, 1.0, doc="Adam step size of log alpha, the entropy coefficient; "
                                 "3e-4 as above"),
        "gamma": F("float", 0.99, 0.0, 1.0, doc="discount per decision; PPO's 0.99 (Table 3), so that both methods "
                   "optimize the same return"),
        "tau": F("float", 0.005, 0.0, 1.0, doc="Polyak factor per gradient step of the target critics "
                 "(target <- tau critic + (1 - tau) target); 0.005 as published"),
        "batch_size": F("int", 1024, 1, 1 << 24, doc="[transitions] sampled from the replay memory per gradient "
                        "step; 1024 rather than the published 256: a batch of games gives thousands of transitions "
                        "per decision, and the CPU cost of a step grows slower than its batch"),
        "buffer_decisions": F("int", 200, 1, 10**7, doc="[decisions per row] replay memory length: it keeps the last "
                              "buffer_decisions decisions of every row (games x agents of the side), i.e. rows x "
                              "buffer_decisions transitions, so one value fits 64 CPU games and 16,384 GPU games; "
                              "200 = two whole orbit games (100 decisions), ~90 MB for the pursuers of 512 orbit_2v1 "
                              "games (432 bytes per transition)"),
        "gradient_steps": F("float", 1.0, 1e-6, 1000.0, doc="[per decision] gradient steps per env step (one "
                            "decision of every game); they run after each rollout, round(gradient_steps x "
                            "train.num_steps_per_env) of them, because rollouts are collected without autograd"),
        "target_entropy": F("float", -3.0, -1000.0, 1000.0, doc="[nats] entropy that the learned alpha holds the "
                            "policy at; -3 = -dim(action), the published heuristic: for this untransformed 3-D "
                            "Gaussian a standard deviation of ~0.09 of the control authority per axis"),
        "initial_alpha": F("float", 0.2, 1e-8, 1e6, doc="entropy coefficient before it is learned; skrl's default"),
        "max_grad_norm": F("float", 0.0, 0.0, 1e6, doc="clip of the gradients' global norm per network; 0: no clip, "
                           "as published"),
        "reward_scale": F("float", 1.0, 1e-9, 1e9, doc="factor on the rewards the SAC learners store (logs stay in "
                          "game units), as ppo.reward_scale"),
    },
    "policy": {
        "hidden_dims": F("ints", [256, 256, 128], 1, 65536),
        "activation": F("str", "relu", choices=("relu", "elu", "tanh", "selu", "lrelu")),
        "init_std": F("float", 0.5, 1e-6, 100.0),
        "output_gain": F("float", 1.0, 0.0, 10.0, doc="factor on the actor's initial output-layer weights (bias zeroed "
                         "unless 1): 0.01 makes an untrained policy's mean action almost zero"),
        "obs_normalization": F("bool", True),
        "residual_scale": F("float", 0.0, 0.0, 10.0, doc="s > 0: the pursuers' mean action is selfplay.imitation_teacher's "
                            "plus s tanh(MLP output) (pewarp/rl/residual.py); 0: the MLP alone"),
    },
    "eval": {
        "num_games": F("int", 1000, 1, 1 << 24),
        "seed": F("int", 12345, 0, 2**31 - 1),
    },
}


class _Schema(Mapping):
    """The schema: the shared sections above, then every known domain's own section (its ``CONFIG``, named after it),
    a live view, so that a domain registered later (``pewarp.dynamics.register_domain``) has its section too."""

    def __getitem__(self, key):
        if key in _SHARED:
            return _SHARED[key]
        if key in DOMAINS:
            return get_rules(key).CONFIG
        raise KeyError(key)

    def __iter__(self):
        yield from _SHARED
        yield from domains()

    def __len__(self) -> int:
        return len(_SHARED) + len(domains())

    def __contains__(self, key) -> bool:
        return key in _SHARED or key in DOMAINS


SCHEMA = _Schema()

ABLATIONS = {
    # Table 5. "baseline": no curriculum, reward on the current state error (t_p = 0);
    # "cl": curriculum on the cone only; "pred": prediction reward, fixed final cone; "full": as the task.
    "baseline": {"curriculum.enabled": False, "curriculum.tp": [0.0, 0.0]},
    "cl": {"curriculum.tp": [0.0, 0.0]},
    "pred": {"curriculum.enabled": False},
    "full": {},
}


RETIRED = {
    # key: why it went (a task file that still sets it is refused with this reason; a stored config drops it)
    "rewards.keepin_win": "paying the pursuers for the evader's own fault taught them to steer a frozen evader out "
                          "of its zone instead of capturing it; the fault rule replaced it",
    "train.cuda.curriculum_episodes": "the curriculum follows the run's iterations (curriculum.by, curriculum.until) "
                                      "at every size",
}


TEACHER_KEYS = ("imitation_iterations", "imitation_dagger_iterations", "teacher_loss_coef")


HASHED_WHEN_SET = (("rewards", "capture_charge"), ("rewards", "failure_charge"), ("rewards", "fuel_beyond_evader"), ("rewards", "fuel_match"), ("rewards", "fuel_cap"), ("rewards", "evader_fault_penalty"), ("selfplay", "imitation_iterations"), ("selfplay", "imitation_dagger_iterations"),
                   ("selfplay", "imitation_learning_rate"), ("selfplay", "imitation_teacher"),
                   ("selfplay", "teacher_loss_coef"), ("selfplay", "teacher_loss_iterations"), ("selfplay", "pool_slots"),
                   ("selfplay", "exploiter_iterations"), ("selfplay", "exploiter_sides"), ("selfplay", "exploiter_every"),
                   ("selfplay", "exploiter_init"), ("rewards", "separation_c"), ("rewards", "separation_range"),
                   ("rewards", "clearance_c"), ("rewards", "clearance_range"), ("rewards", "beta_fuel"),
                   ("game", "safety_filter"), ("game", "safety_brake_frac"), ("game", "safety_margin"),
                   ("game", "safety_evader_motion"), ("policy", "residual_scale"))
"""Keys added to the schema after runs were made with it, hashed only where they depart from their schema
default (which leaves the training as it was): a run made before a key existed keeps its hash."""


STAGES = ("warmup_iterations", "imitation_iterations", "imitation_dagger_iterations", "exploiter_iterations")
"""The ``selfplay`` lengths of the stages before and between the self-play phases, which a shorter run shrinks."""
