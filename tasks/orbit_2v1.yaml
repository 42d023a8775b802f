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
  beta: 0.01                  # efficiency penalty per (m/s)^2
  crash_penalty: 200.0        # extra terminal penalty when the pursuers collide (not in the paper)
  terminal_error_max: 5.0     # failure branch -psi min(err, 5): bounds the worst terminal value for the fault rule;
                              # err passes 5 only beyond ~300 km or an angle of ~180 deg at the final cone

curriculum:                   # Table 4, linear over N games ended across the batch
  enabled: true
  by: iterations              # the run's PPO iterations move it (same schedule at every batch size)
  until: 0.5                  # final values reached half-way through the run
  L: [100.0, 50.0]            # [km] initial, final generatrix length
  theta: [60.0, 30.0]         # [deg] initial, final half-angle
  tp: [600.0, 1200.0]         # [s] prediction horizon: 1 -> 2 decision intervals (DESIGN.md)

presets:
  paper:                      # the literal Table 4 horizon, 5 s -> 10 s (negligible at GEO)
    curriculum.tp: [5.0, 10.0]

train:
  num_games: 512              # games stepped in parallel on a CPU (2 cores: ~10 min for the default run)
  num_steps_per_env: 50       # decisions per rollout per game (half a game)
  phases: 8                   # alternating self-play phases (pursuer, evader, ...)
  iterations: 12              # PPO iterations per phase
  save_interval: 4            # [iterations] checkpoint period inside a phase
  cuda:                       # what a CUDA device uses instead (H100: ~3 min for orbit_3v1)
    num_games: 16384
    phases: 10
    iterations: 20

selfplay:
  mode: alternating           # alternating | simultaneous (the paper's Algorithm 1)
  first_side: pursuer
  latest_prob: 0.8            # the opponent is its latest snapshot with this probability, else an older one
  pool_size: 16               # snapshots kept per side

ppo:                          # Table 3
  learning_rate: 1.0e-4
  gamma: 0.99
  lam: 0.95
  clip_param: 0.2
  num_learning_epochs: 10
  num_mini_batches: 4         # thousands of samples per minibatch instead of Table 3's 128
  entropy_coef: 0.0
  value_loss_coef: 1.0
  max_grad_norm: 1.0
  schedule: fixed
  desired_kl: 0.01

policy:                       # Table 3: [256, 256, 128], ReLU; the tanh output is the env's norm clip
  hidden_dims: [256, 256, 128]
  activation: relu
  init_std: 0.5
  obs_normalization: true

eval:
  num_games: 1000             # scenarios in one batch
  seed: 12345
