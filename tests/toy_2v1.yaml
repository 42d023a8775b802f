# Test-only task of the toy domain (tests/toy_domain: a planar double integrator), registered by
# tests/test_toy_domain.py as domain "toy". Small: 2 pursuers, 20 s games of 40 decisions, a 100 m x 100 m
# arena. Its speed limits, arena and axis fallback speed are its own section (toy: below).
task: toy_2v1
domain: toy
description: toy planar double integrator, 2 pursuers vs 1 evader (test-only)
seed: 0

game:
  num_pursuers: 2
  decision_interval: 0.5      # [s]
  substeps: 2
  horizon: 20.0               # [s] = 40 decisions
  pursuer_u_max: 2.0          # [m/s^2]
  evader_u_max: 2.0
  d_safe_pp: 1.0
  d_safe_pe: 1.0
  cone_axis: [-1.0, 0.0, 0.0] # in the plane
  pos_scale: 20.0
  vel_scale: 5.0

init:
  evader: [20.0, 10.0, 0.0]   # everyone starts on the mid-plane z = 0 (balls drawn in 3-D: z is put back on it
  evader_jitter: [0.0, 2.0]   # at the first substep)
  pursuers: [[-20.0, 0.0, 0.0], [-20.0, 6.0, 0.0]]
  pursuer_shell: [0.0, 2.0]
  pursuers_relative_to_evader: false

toy:                          # the toy's own section (tests/toy_domain CONFIG)
  speed_max: 5.0
  evader_speed_max: 4.0
  arena_lo: [-50.0, -50.0, -1.0]
  arena_hi: [50.0, 50.0, 1.0]
  axis_min_speed: 0.2

rewards:
  k_L: 0.01
  psi: 5.0
  beta: 1.0e-3
  terminal_error_max: 20.0

curriculum:
  enabled: true
  by: iterations
  until: 0.5
  L: [8.0, 4.0]
  theta: [90.0, 45.0]
  tp: [1.0, 2.0]

train:
  num_games: 16
  num_steps_per_env: 8
  phases: 2
  iterations: 1
  save_interval: 1
  cuda: {num_games: 256, phases: 2, iterations: 1}

selfplay:
  mode: alternating
  warmup_iterations: 0
  anchor_prob: 0.5            # scripted anchors through the shared makers: ref:guidance is pure pursuit here
  pursuer_anchors: [idle, flee]
  evader_anchors: [guidance, idle]

ppo:
  num_learning_epochs: 2
  num_mini_batches: 2

policy:
  hidden_dims: [32, 32]
  init_std: 0.3

eval:
  num_games: 32
  seed: 12345
