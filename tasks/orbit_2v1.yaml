# Orbital pursuit-evasion near GEO, 2 pursuers vs 1 evader: the paper's Table 2 scenario with the
# Table 3 rewards and Table 4 curriculum. Frame: Hill/QSW, x radial outward, y along-track,
# z orbit normal (DESIGN.md). Distances in km, times in s, delta-v in m/s, angles in degrees.
task: orbit_2v1
domain: orbit
description: 2 pursuers vs 1 evader near GEO (paper Table 2)
seed: 0

game:
  num_pursuers: 2
  decision_interval: 600.0    # T_d [s]
  substeps: 10                # RK4 substeps per decision (60 s each)
  horizon: 60000.0            # t_f [s] = 100 decisions
  pursuer_u_max: 2.0          # dv_max [m/s per decision], norm-clipped
  evader_u_max: 2.0           # [m/s per decision], same authority as the pursuers
  perturbation: 0.0           # sigma_a as a fraction of dv_max / T_d per axis (Table 8 uses 0.05)
  d_safe_pp: 1.0              # [km] pursuer-pursuer safety distance
  d_safe_pe: 1.0              # [km] pursuer-evader safety distance
  capture_rule: any           # any | all pursuers inside the cone
  cone_axis: [1.0, 0.0, 0.0]  # +x: radial outward, approach from the zenith (DESIGN.md)
  pos_scale: 100.0            # [km] observation scale of positions
  vel_scale: 0.01             # [km/s] observation scale of velocities

init:
  evader: [80.0, 70.0, 150.0]       # [km] evader's nominal start (Table 2)
  evader_jitter: [0.0, 0.0]         # [km] evader starts exactly at the nominal point
  pursuers: [[0.0, 0.0, 0.0]]       # offsets from the evader [km]
  pursuer_shell: [80.0, 120.0]      # [km] pursuers uniform in this shell around the evader
  pursuers_relative_to_evader: true # every agent starts on a closed relative orbit

orbit:
  keepin_radius: 100.0        # l [km] around the evader's unforced trajectory
  mu: 398600.4418             # [km^3/s^2]
  a_ref: 42164.17             # [km] GEO radius

rewards:                      # Table 3
  lambda_pred: 1.0
  lambda_term: 1.0
  lambda_eff: 1.0
  mu_pred: 1.0
  mu_term: 1.0
  mu_eff: 1.0
  wd_pred: 0.5                # prediction reward weights
  wa_pred: 0.5
  k_L: 5.0
  k_theta: 5.0
  phi: 200.0                  # success reward
  psi: 100.0                  # failure penalty coefficient
  wd_term: 0.5
  wa_term: 0.5
  beta: 0.01                  # efficiency penalty per (m/s)^2. Not the lever for delta-v against a still evader (2-core
                              # CPU, 512 games, seed 0, 1000 games, own / ref:flee / still; 35.3 m/s against a still one at
                              # 0.01, CW guidance 33.0): 0.03 gave 50.4 / 53.2 / 35.6 m/s, 0.1 49.2 / 53.4 / 34.8, captures
                              # 99.9-100%. A quadratic price barely charges small burns, and the learned pursuers never coast:
                              # below 5% of the authority in 0.6% of their decisions against a still evader, CW guidance 22%
  beta_fuel: 6.0              # the pursuers' linear price per m/s of |u| (the fuel). It buys the delta-v line: the discount's
                              # time pressure had the learned pursuers burn for a capture a decision sooner (2-core CPU, seed 0,
                              # 1000 games, own / ref:flee / still evader against CW guidance on the same games). At 0 the still
                              # evader cost 35.3 against 33.0 m/s (orbit_3v1 51.7 against 48.9); 0.2 (charging the evader too,
                              # then) 35.2; 2 (the pursuers' alone, as since) 53.0 / 51.2 / 33.7 against 57.2 / 58.2 / 33.0,
                              # closer, not below. At 6 (2295 s beside another run): 49.7 / 48.4 / 32.1 against 54.5 / 58.2 /
                              # 33.0, every column below, captures 99.8 / 100 / 99.9%, a fresh evader of 40 iterations 0.0%;
                              # orbit_3v1 at 6: 61.5 / 73.9 / 48.4 against 65.9 / 84.3 / 48.9, captures 99.7-100%, a fresh
                              # evader 0.1% (BENCHMARKS.md, "The pursuers' fuel price"), all charged in full (below)
  fuel_beyond_evader: true    # the price charges only the |u| a pursuer burns beyond the evader's |u| in the same decision
                              # (DESIGN.md, Rewards). Charged in full, a fresh evader of the GPU budget (200 it x 16,384, seed
                              # 0, one H200) beat these pursuers in 90.6% of games (orbit_3v1 17.5%), against 0.4% / 0.0% at
                              # beta_fuel 0 (H100), though they spent ~300 of their 400 m/s in the games they lost: frugal
                              # everywhere, as CW guidance is (75.1%). Beyond the evader's burn (one H100): 42.0% [39.0,
                              # 45.1] (orbit_3v1 at 6: 0.0%), delta-v 56.5 / 52.0 / 32.9 against CW's 61.3 / 58.2 / 33.0. 2-core CPU
                              # (3123 s beside another run, seed 0): captures 100 / 100 / 100%, delta-v 49.0 / 51.3 / 32.5
                              # against 53.1 / 58.2 / 33.0, a fresh evader of 40 iterations 0.0% [0.0, 0.4]. The failure
                              # charge (rewards.failure_charge, off) on one GPU: 81.8% with the price in full, 34.4% beside
                              # this rule; it did not remove the exploit, since the pursuers never gave up
  fuel_match: decision        # the price spares the evader's |u| of the same decision only. 'game' (the evader's burns a
                              # pursuer has not matched carry to its later decisions, DESIGN.md, Rewards) cost more against a
                              # still evader, whose credit is always 0: the policy cannot observe its credit and spends for the
                              # average one (2-core CPU, seed 0, two runs at once, 1000 games, own / ref:flee / still against CW
                              # guidance): 52.6 / 52.1 / 33.45 against 55.5 / 58.2 / 33.0 m/s (2569 s); orbit_3v1 63.1 / 76.8 /
                              # 49.5 against 66.3 / 84.3 / 48.9 (2298 s); captures 99.8-100%, a fresh evader of 40 it 0.0% both
                              # (on one H200 at the GPU budget: 49.2%)
  fuel_cap: 30.0              # [m/s] the price charges each pursuer's first 30 m/s of delta-v in a game, then burns are free
                              # (DESIGN.md, Rewards). Without a cap a fresh evader of the GPU budget (200 it x 16,384, seed 0)
                              # won 42.0% (H100) by running out the clock, 45.9% against GPU-size exploiters, 49.2% with the
                              # credit; on one H200 at 30: 0.0% [0.0, 0.4], captures 99.9 / 100 / 100%, delta-v 61.0 / 52.8 /
                              # 32.7 against CW guidance's 66.5 / 58.2 / 33.0; at 20: 0.0%, but 34.2 against a still evader
                              # (docs/exploit_orbit_gpu_cap). 2-core CPU at 30 (1929 s, one thread, beside another job for most
                              # of it): a fresh evader of 40 it 0.0% [0.0, 0.4], captures 100 / 100 / 100%, delta-v 48.9 /
                              # 51.5 / 32.2 against 53.1 / 58.2 / 33.0
  crash_penalty: 200.0        # extra terminal penalty when the pursuers collide (not in the paper)
  terminal_error_max: 5.0     # failure branch -psi min(err, 5): bounds the worst terminal value for the fault rule;
                              # err passes 5 only beyond ~300 km or an angle of ~180 deg at the final cone

curriculum:                   # Table 4: linear from the initial to the final values
  enabled: true
  by: iterations              # the run's PPO iterations move it, the same schedule at every batch size. Table 4's
                              # count of N = 60,000 games never came close on the CPU (512 games end ~25,000 in a
                              # run), which then trained at a cone it was never evaluated at
  until: 0.25                 # final values at a quarter of the run (the end of the warm-up): three quarters
                              # of the training at the cone of the evaluation
  episodes: 60000             # N, used only with by: games (the paper preset)
  L: [100.0, 50.0]            # [km] initial, final generatrix length
  theta: [60.0, 30.0]         # [deg] initial, final half-angle
  tp: [600.0, 1200.0]         # [s] prediction horizon: 1 -> 2 decision intervals (DESIGN.md)

presets:
  paper:                      # Tables 3 and 4 as printed: t_p 5 s -> 10 s (negligible at GEO), N = 60,000 games,
    curriculum.tp: [5.0, 10.0]   # the paper's PPO settings, plain self-play (no warm-up, no anchors)
    curriculum.by: games
    ppo.learning_rate: 1.0e-4
    ppo.schedule: fixed
    ppo.num_learning_epochs: 10
    ppo.num_mini_batches: 4
    ppo.use_clipped_value_loss: true
    selfplay.warmup_iterations: 0
    selfplay.anchor_prob: 0.0
    selfplay.opponent_actions: stochastic
    policy.output_gain: 1.0

train:
  num_games: 512              # games stepped in parallel on a CPU
  num_steps_per_env: 50       # decisions per rollout per game (half a game)
  phases: 8                   # alternating self-play phases after the warm-up (evader, pursuer, ...)
  iterations: 15              # PPO iterations per phase: 40 + 8 x 15 = 160 in all
  save_interval: 5            # [iterations] checkpoint period inside a phase
  cuda:                       # what a CUDA device uses instead: the same schedule on 32x the games
    num_games: 16384
    phases: 8
    iterations: 15

selfplay:
  mode: alternating           # alternating | simultaneous (the paper's Algorithm 1)
  first_side: pursuer
  latest_prob: 0.8            # the opponent is its latest snapshot with this probability, else an older one
  pool_size: 16               # snapshots kept per side
  opponent_actions: deterministic  # frozen opponents play their mean, as in evaluation: a sampled untrained evader
                              # (std 0.5 of 2 m/s per axis) random-walks out of its zone in 40-60% of games
  warmup_iterations: 40       # pursuers against the anchors alone first: 40 iterations alone took a still evader
                              # from 0 to 98.7% (CPU, orbit_3v1)
  anchor_prob: 0.5            # half of every phase's games against a scripted opponent. CPU A/B (orbit_3v1, 1000 games,
                              # final cone; idle / flee / own evader): no anchors 71.9 / 45.5 / 74.6%, 0.3 of
                              # [idle, flee] 98.5 / 51.7 / 96.2%, 0.5 of [idle, flee] 98.3 / 65.0 / 89.8%,
                              # 0.5 of [flee] 92.4 / 91.2 / 96.7%: without anchors the pursuers forget how to
                              # catch anything but the evader of the moment, and ref:flee needs the most practice
  pursuer_anchors: [idle, flee, flee]  # a third still, two thirds fleeing (the list is split in equal shares)
  evader_anchors: [guidance, idle]  # the evader meets CW guidance, the strongest pursuer it is judged against, and
                              # pursuers that do nothing: trained only against approaching pursuers, one evader
                              # fled out of its zone in 94% of games when nobody chased it
  teacher_loss_coef: 1.0      # CW guidance's action at the pursuers' own states in every pursuer update (DESIGN.md,
                              # Strength). A fresh evader trained 40 iterations against the final pursuers (2-core
                              # CPU, 512 games, 1000 games scored) wins 24.6% without it (time-outs) and 0.0% with it,
                              # as against CW guidance itself; capture of own / flee / still 100 / 100 / 100%,
                              # delta-v 56.3 / 53.6 / 35.3 m/s (CW guidance 59.0 / 58.2 / 33.0)
                              # Faded to zero over the run instead (teacher_loss_iterations 100, seed 0, 1599 s beside
                              # another job): 49.6 / 49.4 / 35.2 m/s (CW 52.9 / 58.2 / 33.0), captures 99.8-100%; against
                              # a still evader they capture in 7769 s where CW takes 8217: faster, not cheaper
  imitation_teacher: cw(aim_by=team)  # CW guidance with the team's aim points spread from the observed positions:
                              # the shared pursuer policy cannot see the index that ref:guidance spreads them by
  exploiter_iterations: 0     # exploiter phases (40 it, a fresh evader after the warm-up and each pursuer phase,
                              # pool_slots 8, pfsp) without the teacher: 57.4% at latest_prob 0.5, 10.6% at 0.25
                              # (from 24.6%), 1.7x the training time; with the teacher 0.0% either way: not needed

ppo:                          # Table 3, except where said
  learning_rate: 1.0e-3       # Table 3: 1e-4, with which 96 iterations of 4 minibatches (~4,000 gradient steps)
                              # left the pursuers at 9% of a still evader
  gamma: 0.99
  lam: 0.95
  clip_param: 0.2
  num_learning_epochs: 5      # Table 3: 10; with 16 minibatches 80 gradient steps per update (was 40)
  num_mini_batches: 16        # 3,200 (pursuers) / 1,600 (evader) samples each on the CPU; Table 3's 128 suits one env
  entropy_coef: 0.0
  value_loss_coef: 1.0
  max_grad_norm: 1.0
  schedule: fixed             # RSL-RL's KL-adaptive schedule sat at its ceiling of 1e-2 (the KL of this 3-D Gaussian
                              # stays under desired_kl / 2) and one CPU warm-up collapsed there, 0.79 -> 0.05
                              # success in 40 iterations; fixed 1e-3: idle / flee / own 100 / 99.6 / 99.3%
  desired_kl: 0.01
  use_clipped_value_loss: false  # value clipping moves the critic at most clip_param = 0.2 per update in return
                                 # units: returns of hundreds (phi = 200) never caught up

policy:                       # Table 3: [256, 256, 128], ReLU; the tanh output is the env's norm clip
  hidden_dims: [256, 256, 128]
  activation: relu
  init_std: 0.5
  output_gain: 0.01           # the untrained actor's mean action is ~0: the first evader is a still one, not a
                              # fixed push in some direction that flies it out of its zone
  obs_normalization: true

eval:
  num_games: 1000             # scenarios in one batch
  seed: 12345
