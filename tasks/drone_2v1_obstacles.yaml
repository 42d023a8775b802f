# Multi-drone pursuit-evasion among static spherical obstacles, 2 pursuers vs 1 evader: the paper's
# Section 4.6.6 / Table 13 obstacle-rich variant of drone_2v1 (same game, rewards and curriculum).
# Touching an obstacle ends the game as a loss for the side that touched it; every agent's observation gains
# the vector to the nearest obstacle surface and its distance, and R_obstacle = -c exp(-d_obs/scale)
# is added to every agent's reward (DESIGN.md "Drone game"). Point masses in a
# fixed local frame, x and y horizontal, z up, the ground at z = 0. Distances in m, times in s,
# speeds in m/s, accelerations in m/s^2, angles in degrees.
#
# Balance (scripted policies as for drone_2v1, 1000 games each, seed 1): zero actions: 100% time-out.
# A pursuer flying straight at the evader crosses a sphere in about a third of the games (33% per
# pursuer), so pursuit without avoidance crashes in 40-45%; with a simple brake-and-slide avoidance
# on both sides: 89-94% capture of a still evader (1.9-8% pursuer crash), 79-87% against the
# repulsion flee and 30-59% against the look-ahead flee, against 98-100%, 82-91% and 22-60% without
# obstacles: harder for the pursuers, not one-sided (paper Table 13: 94.2% -> 89.6%). The obstacle layout is
# kept as DESIGN.md; the game and learner settings changed with drone_2v1 (see that file and below). With
# the evader at 7 m/s (0.2 s decisions, eval seed 12345, 500 games), pure pursuit without avoidance
# captures 56.2% of a still evader and 49.4% of ref:flee, the rest mostly obstacle crashes; ref:guidance of
# this task is pure pursuit with brake-and-slide avoidance (pewarp/opponents.py): against the arena's faces
# and the nearest sphere alone 90.4% and 89.0% (5.8% and 8.6% pursuer crashes, 3.8% and 2.4% within
# d_safe_pe of the evader). Its braking at 0.5 of a_max, 2 m short of a surface, was the best of 0.3-0.7 and
# 1-4 m (87.4-90.8% of a still evader, 76.2-91.4% of ref:flee); the crashes were pursuers sliding fast round
# the one sphere they see into a second one. With the evader's safety sphere also avoided (in its frame,
# braking at 0.8 of a_max to stop 2 m outside it) and the speed held to sqrt(2 (0.2 a_max) (gap - 2 m)) + 4 m/s
# near the nearest sphere: 97.2% and 94.8% (0.8% and 1.6% crashes); speed floors of 2-3 m/s let ref:flee run
# away, 5-6 m/s crashed more. Last, the two aim points spread away from each other by the observed positions
# (0.7 of the cone's radius) instead of by the pursuer's index, which the pursuers' observation does not show:
# 98.6% and 97.6%. That is the teacher the pursuers learn from (selfplay.imitation_teacher).
task: drone_2v1_obstacles
domain: drone
description: 2 pursuer drones vs 1 evader drone among 6 spherical obstacles (paper Section 4.6.6, Table 13)
seed: 0

game:
  num_pursuers: 2
  decision_interval: 0.2      # T_d [s]: a decision is held for 2 integration steps of dt = 0.1 s (DESIGN.md's dt;
                              # constraints are checked after each). Deciding every 0.1 s made a game 300
                              # decisions, and credit for an approach that takes ~11 s did not reach the early actions.
  substeps: 2                 # the constant-acceleration update is exact over each 0.1 s substep
  horizon: 30.0               # t_f [s] = 150 decisions
  pursuer_u_max: 5.0          # a_max [m/s^2], norm-clipped (Table 10)
  evader_u_max: 5.0           # [m/s^2], same authority as the pursuers
  perturbation: 0.0           # sigma_a as a fraction of a_max per axis (Table 8 uses 0.05)
  d_safe_pp: 2.0              # [m] pursuer-pursuer safety distance (Table 10)
  d_safe_pe: 2.0              # [m] pursuer-evader safety distance (Table 10)
  capture_rule: any           # any | all pursuers inside the cone
  cone_axis: [-1.0, 0.0, 0.0] # fallback axis while the evader is almost still: a still evader is
                              # taken as heading +x (away from the pursuers), its tail is -x
  pos_scale: 50.0             # [m] observation scale of positions
  vel_scale: 10.0             # [m/s] observation scale of velocities (the speed limit)

init:
  evader: [100.0, 50.0, 10.0]       # [m] evader's nominal start (Table 10)
  evader_jitter: [0.0, 5.0]         # [m] uniform in a ball of 5 m around it (Table 10)
  pursuers: [[0.0, 0.0, 10.0], [10.0, 0.0, 10.0]]  # [m] nominal starts (Table 10, absolute)
  pursuer_shell: [0.0, 5.0]         # [m] each uniform in a ball of 5 m around its nominal start
                                    # (the two balls are 10 m apart: in ~0.05% of games the pursuers
                                    # start closer than d_safe_pp and lose at the first decision)
  pursuers_relative_to_evader: false

drone:
  speed_max: 10.0             # [m/s] speed limit of every drone (not in the paper)
  evader_speed_max: 7.0       # [m/s] the evader's own limit. At the pursuers' 10 m/s, a learned evader that flees straight
                              # keeps its distance for the whole game (self-play pursuers captured 0-2% of them at the
                              # final cone, docs of the earlier runs); the paper's 12.8 s mean capture (Table 12) for a
                              # 112 m start is what pursuit of an evader much slower than the pursuers takes
  arena_lo: [-200.0, -200.0, 0.0]   # [m] arena box: the ground z = 0 and the walls; leaving it
  arena_hi: [200.0, 200.0, 50.0]    # [m] ends the game (pursuer: crash, evader: it loses)
  axis_min_speed: 0.5         # [m/s] below this evader speed the cone axis is game.cone_axis

obstacles:                    # the paper says "several large, spherical obstacles"; DESIGN.md: 6, radius 4-8 m
  count: 6                    # spheres per game, placed afresh from each game's random state at every reset
  radius: [4.0, 8.0]          # [m] radius, uniform
  region_lo: [10.0, -10.0, 2.0]     # [m] centres uniform in this box, between the pursuers' and
  region_hi: [90.0, 60.0, 30.0]     # [m] the evader's starts (the straight line joining them crosses it)
  clearance: 3.0              # [m] minimum gap between a sphere's surface and any start position
                              # (obstacles never overlap each other; a sphere not placed in 64 tries is dropped)
  c: 0.2                      # R_obstacle = -c exp(-d_obs / scale), DESIGN.md (its c = 1, scale 1 m). c is also a
                              # pursuer's largest loss per decision in the fault rule, so every crash costs c per decision
                              # left on top: at c = 1 up to 150 more. 0.2 keeps the warning at a fifth of R_pred's scale
  scale: 3.0                  # [m] felt 3x further out than at 1 m: the drones close at up to 17 m/s, 1.7 m per substep.
                              # c 1 at this scale (a stronger warning, crashes priced up to 150 higher): the warm-up alone
                              # (256 games, 2-core CPU) captured 33.5% of 200 still evaders at iteration 120 against 40% at 0.2.
                              # Tried and dropped, the same warm-up test: potential-based shaping (R = Phi(after) - Phi(before),
                              # Phi = -c exp(-d/3 m), a game's sum within [-c, c], so the crash price rises by c once, not
                              # per decision): c 5: 25.0%, c 20: 33.5% (45.5% at iteration 90, then falling) against 40%
                              # (43.0% when the task file ran again beside ppo.schedule=adaptive, which reached 15.0%).
                              # Also dropped (2026-12-17, the same test): near-field obstacle observations (the outward
                              # normal of the nearest sphere times w = exp(-d / 5 m), and w, at the agent and at its position
                              # 1.5 s ahead, instead of the surface vector / 50 m): 29.5% against 43.0%; and exploration noise
                              # correlated across decisions (AR(1), rho 0.7 and 0.9, std 0.1): 0% of them,
                              # the pursuers hung back (65% time-outs at iteration 90) after more early ground crashes

rewards:                      # Table 3
  lambda_pred: 1.0
  lambda_term: 1.0
  lambda_eff: 1.0
  mu_pred: 1.0
  mu_term: 1.0
  mu_eff: 1.0
  wd_pred: 0.5                # prediction reward weights
  wa_pred: 0.5
  k_L: 0.01                   # Table 3: 5. The distance term is exp(-k_L ((|r|-L)/L)^2): at k_L = 5 it is zero beyond
                              # ~1.5 L = 8-15 m while the drones start 112 m apart, so it says nothing about closing in,
                              # and the angle term alone paid pursuers for hanging back behind the evader (they flew
                              # 200 m away); at 0.0003 it was flat (0.997 at 20 m, 0.85 at 120 m) and pursuers stopped
                              # ~50 m short. At 0.01 its 1/e distance is 10 L (50-100 m): from a 5 m cone 0.91 at 20 m,
                              # 0.37 at 55 m, 0.02 at 105 m. Pursuers alone against a still evader closed from 127 m to
                              # 47 m in 12 CPU iterations with it (at 0.0003 or 0.03 they were 59-111 m away at the end)
  k_theta: 5.0
  phi: 200.0                  # success reward
  psi: 5.0                    # failure penalty coefficient (Table 3: 100; see the note below)
  wd_term: 0.5
  wa_term: 0.5
  beta: 1.0e-4                # efficiency penalty per (m/s^2)^2 per decision: Table 3's 0.01 per
                              # (m/s)^2 of the delta-v a*dt of one decision (0.01 * dt^2). Table 3's
                              # 0.01 per (m/s^2)^2 would cost up to 75 per 300-decision game at full
                              # thrust (vs 4 in the orbit task) and swamp the prediction reward.
  crash_penalty: 0.0          # extra terminal penalty for collisions and crashes (not in the paper; drone_2v1: 400): none. The fault rule
                              # alone makes a crash worse than any continuing play. With the error cap at 60 a crash cost
                              # about -550 at 100 against a capture's +200, and the pursuers hung back (0% captures). With
                              # the cap at 12 (2-core CPU, the default run, 500 games, idle / flee / own evader):
                              # 0: 52.4 / 29.2 / 6.8% (this file before the imitation stage); 100: 6.6 / 0.0 / 0.0% at
                              # iteration 265 of 310 (its warm-up won 29% of its games at the end against 52% at 0)
  pe_collision_penalty: 50.0  # the same when a pursuer comes within d_safe_pe = 2 m of the evader. The capture shell
                              # is 2-5 m: at 400 an approach risked twice what a capture pays, and pursuers trained so
                              # stopped about 50 m short of a still evader (docs/drone_2v1_cpu)
  terminal_error_max: 12.0    # failure branch -psi min(err, 12): the worst time-out costs 60, and by the fault rule a crash
                              # costs 60 + c per decision left. 12 is the error of pursuers still at their start (112 m:
                              # 0.5 * 107 / 5 + 0.5 * 3 = 12.2), so every time-out nearer than that is priced as before.
                              # CPU A/B, the warm-up alone for 120 iterations (256 games, the spheres at full size from iteration
                              # 73; 200 games vs a still evader): the former 60 with crash_penalty 100, c 1, scale 1 m:
                              # 0.0%; 12 with crash_penalty 0, c 0.2, scale 3 m: 40.0% (893 s, two runs at once)
  # Why psi 5 and not Table 3's 100: the failure branch of R_terminal scales with (|r| - L) / L, and
  # with L = 5 m an evader 300 m away makes it about -psi * 30. At psi = 100 that is -3000 for
  # playing to t_f, far worse than crashing into the ground at once (-psi * ~10 - crash_penalty),
  # and the trained pursuers did exactly that (99% ground crashes within 3 s, seen in evaluation).
  # At psi = 5 the timeout penalty stays within [-60, 0] (the error cap) and any crash costs more.

curriculum:                   # linear over the run's PPO iterations (DESIGN.md drone column)
  enabled: true
  by: iterations              # moved by the run's iterations: the cone and the obstacles are final at the end of the
  until: 0.2                  # pursuers' warm-up (40 of 200 iterations); self-play trains at what is evaluated.
                              # drone_2v1 reaches its final cone at 0.25: here the growing spheres need the time
                              # (by games, N = 8,000, the values depended on how long the games lasted)
  episodes: 8000              # N games ended across the batch, used only with by: games
  L: [10.0, 5.0]              # [m] initial, final generatrix length (Table 10: final 5 m)
  theta: [90.0, 45.0]         # [deg] initial, final half-angle (Table 10: final 45 deg)
  tp: [2.0, 4.0]              # [s] prediction horizon, 10 -> 20 integration steps (DESIGN.md: 0.5 -> 1.0 s). The
                              # prediction r + v t_p is what makes R_pred reward the velocity towards the target;
                              # at 1 s a drone at 10 m/s moves its prediction by 10 m, small next to a 112 m gap.
  obstacle_radius: [1.0, 1.0] # fraction of each sphere's drawn radius (4-8 m) when a game starts: full size throughout since
                              # the pursuers start from the cloned avoiding pursuit (selfplay.imitation_iterations), which
                              # flies round full spheres already. Warm-up diagnostic (256 games, 2-core CPU, learning rate
                              # 1e-4, 200 games at full size, still / ref:flee after 0, 20, 40 PPO iterations): growing
                              # spheres 76.5 / 80.0, 76.0 / 22.0, 70.5 / 57.0%; full spheres 75.0 / 78.0, 79.0 / 38.0,
                              # 79.0 / 20.5% (against ref:flee both swing by tens of points between evaluations).
                              # Before the imitation stage [0.1, 1.0] was needed, for this reason: at full size from the
                              # start, the pursuers learned to hang back rather than fly through the spheres (the fault
                              # rule makes a crash cost more than any game played out): 0% captures of a still evader after a 150-iteration warm-up
                              # (final distance 48 m; 2-core CPU, docs/drone_2v1_obstacles_cpu before this change), the
                              # same with R_obstacle's scale at 3 m, with or without the crash penalty (100 iterations,
                              # 256 games: 88-95 m away). From 0.1 (spheres of 0.4-0.8 m) the pursuers learned the
                              # pursuit: 23% of the warm-up's games captured at iteration 40, 62-70% at 50-70 (spheres
                              # at about half size), then 21% at full size (iteration 150), 0-5% in self-play, and 0%
                              # in evaluation again (docs/drone_2v1_obstacles_cpu; 1409 s on the 2-core CPU beside
                              # other jobs), all that with the error cap at 60. Kept: with the cap at 12 (rewards above) the same
                              # schedule's pursuers capture 52.4% of a still evader at full size; the avoidance is
                              # still the weak part (43-80% sphere crashes)

train:
  num_games: 512              # games stepped in parallel (CPU default; use --num_games 16384+ on a GPU)
  num_steps_per_env: 50       # decisions per rollout per game
  phases: 8                   # self-play phases after the warm-up, alternating evader / pursuer
  iterations: 20              # PPO iterations per phase: 40 + 8 x 20 = 200 in all, after 40 imitation rollouts
  save_interval: 5            # [iterations] checkpoint period inside a phase
  cuda:                       # what a CUDA device uses instead (stated here: a task has no hidden GPU default)
    num_games: 16384          # 32x the CPU run's 512 games: each PPO update averages over 32x as many games
    phases: 8                 # as the CPU run
    iterations: 20            # as the CPU run (200 updates in all): the larger batch makes each update better, not more.
                              # On an H100: 357 s of training beside the drone_2v1 run, 95.0 / 93.2 / 86.2% (still /
                              # ref:flee / own final evader, 500 games, docs/drone_2v1_obstacles_gpu)

selfplay:
  mode: alternating           # alternating | simultaneous (the paper's Algorithm 1). Simultaneous self-play (both sides
                              # learning in every iteration, 4 x 40, no anchors) left pursuers that caught 0-21% of a
                              # still evader (docs of the earlier runs); with a warm-up and scripted anchors each side
                              # learns against opponents that do not move with it
  first_side: pursuer
  latest_prob: 0.8            # the opponent is its latest snapshot with this probability, else an older one
  pool_size: 16               # snapshots kept per side
  opponent_actions: deterministic  # frozen opponents play their mean, as in evaluation
  warmup_iterations: 40       # pursuers against the anchors alone first, after the imitation stage (below), which gives
                              # them the pursuit and the avoidance that the 150 iterations of drone_2v1's warm-up had to
                              # find; PPO after the cloning kept a still evader's captures (75-79%) and lost those of
                              # ref:flee (78% -> 20-57% in 20-60 iterations), so the warm-up is short.
                              # Before the imitation stage it was 150, as drone_2v1: drone_2v1 on the CPU (256 games, 2-core), pursuers
                              # against a still evader alone: 0% for 45 iterations while they learn to fly 110 m, then
                              # 29% at 60, 57% at 105, 87% at 120, 90% at 135. With 40 iterations (the orbit tasks'
                              # warm-up) a run ended at 42% of a still evader and 0% of ref:flee. Here, with the spheres
                              # at full size from iteration 72 of a 240-iteration warm-up (256 games, 200 still evaders at
                              # the final size): 29% at 60, 43% at 90, then 34-49% up to 240 (40.5% at the end, 1878 s
                              # beside other jobs): a longer warm-up does not buy the avoidance on the CPU
  imitation_iterations: 40    # rollouts of ref:guidance (pure pursuit with avoidance, the file's head: 98.6% of a still
                              # evader, 97.6% of ref:flee; 90.4 / 89.0% in the runs of this note and the next one's first
                              # lines) cloned into the pursuers' actor and critic before the warm-up
                              # (DESIGN.md "Self-play"). Without it the pursuers never found the swerve: 43-52% of a still
                              # evader with 43-80% sphere crashes, after denser penalties, a potential, near-field
                              # observations, correlated noise and a 240-iteration warm-up (the notes above and below).
                              # After 40 rollouts at 256 games (2-core CPU, 200 games at full size): 75-80% of a still
                              # evader, 78-84.5% of ref:flee. The default run with it (2-core CPU beside another run,
                              # 2141 s, 500 games, still / ref:flee / own final evader): 67.6 / 33.6 / 9.2% against
                              # 52.4 / 29.2 / 6.8% before (docs/drone_2v1_obstacles_cpu); sphere crashes 31-47% (were
                              # 43-80%), 38.6% collisions with its own evader
  imitation_teacher: guidance
  teacher_loss_coef: 3.0      # the teacher's squared action error at the learner's own states, in every pursuer update's
                              # PPO loss (DAgger inside PPO, DESIGN.md "Self-play"), held for the whole run. The default run
                              # without it (2-core CPU, 500 games, still / ref:flee / own final evader): 67.6 / 33.6 / 9.2%;
                              # with 3: 86.6 / 79.6 / 70.8% (3054 s beside another run; docs/drone_2v1_obstacles_cpu).
                              # The term fell from 0.74 (the cloned actor at its own states, 0.02-0.08 at the teacher's)
                              # to 0.05-0.07. At 30 its first 20 iterations ran as at 3 (teacher term, std and success within
                              # a few per cent; RSL-RL clips the summed gradient at max_grad_norm, so the term sets its
                              # direction either way), and that run was stopped to free the core. With today's teacher (the
                              # file's head; 500 games, still / ref:flee / own final evader): evader sphere and speed limit
                              # with the index spread, 86.6 / 79.8 / 76.0% (9.6% of games against a still evader ended with
                              # the two pursuers too close: they could not observe which side their teacher meant); with
                              # the team spread 92.6 / 86.8 / 84.0% (2658 s on one core beside another run); the default
                              # run alone (2-core CPU, docs/drone_2v1_obstacles_cpu) 91.6 / 89.2 / 83.4% in 1828 s
  anchor_prob: 0.5            # half of every self-play phase's games against a scripted opponent
  pursuer_anchors: [idle, idle, flee]  # as drone_2v1, measured there: a fleeing evader is the easier one
                              # (cornered at the walls; 96-97% of ref:flee after a 100-iteration warm-up with a third
                              # still evaders, which still caught 0-3% of a still one). The learned evader then
                              # beat the pursuers (0% own) by playing what they had not learned
  evader_anchors: [guidance, idle]  # pure pursuit, the strongest pursuer the evader is judged against, and pursuers
                              # that do nothing (an evader that only meets chasers may fly out of the arena when nobody chases)

ppo:                          # Table 3
  learning_rate: 1.0e-4       # Table 3's: PPO refines the cloned pursuers (selfplay.imitation_iterations) instead of learning
                              # from scratch. At 1e-3 (drone_2v1's) the first update moved the cloned mean action by more
                              # than 1, the action's norm limit (its surrogate loss rose to +0.2), and the warm-up's
                              # captures of still evaders fell from 77% to 0% in 15 iterations (256 games, 2-core CPU);
                              # at 3e-4: 64.5% after 20 iterations, 59.5% after 40; at 1e-4: 76.0% and 70.5%. drone_2v1
                              # learns from scratch at 1e-3; 1e-4 there "moved the 512-game CPU run's policies too little"
  gamma: 0.995                # Table 3: 0.99; a game is 150 decisions and the capture comes after ~60
  lam: 0.95
  clip_param: 0.2
  num_learning_epochs: 5
  num_mini_batches: 16        # 1,600 samples per minibatch at 512 games (Table 3: 128), 5 epochs: 80 gradient steps an
                              # iteration, as the orbit tasks (the runs measured above used these)
  entropy_coef: 0.0
  value_loss_coef: 1.0
  max_grad_norm: 1.0
  schedule: fixed
  desired_kl: 0.01
  use_clipped_value_loss: false  # RSL-RL's value clipping lets the critic move at most clip_param = 0.2 per update,
                                 # in return units: with returns of hundreds (phi 200, crash 400) it never caught up
  reward_scale: 0.01          # the learners see rewards / 100 (returns of order one for Adam at this learning rate);
                              # the logs and reports stay in the game's units

policy:                       # Table 3: [256, 256, 128], ReLU; the tanh output is the env's norm clip
  hidden_dims: [256, 256, 128]
  activation: relu
  init_std: 0.1               # Table 3 gives none; at 0.5 (2.5 m/s^2 of noise per axis) 99% of the first games ended
                              # with a pursuer in the ground or a wall within 13 s, at 0.2 still 96% (the position's
                              # random walk reaches the ground 10 m below in 10-15 s); at 0.1: 71% in the first games.
                              # 0.3 here, for more exploration around the spheres (2-core CPU, 500 games, idle / flee /
                              # own evader): the default run 38.6 / 42.2 / 0.8% against 52.4 / 29.2 / 6.8% at 0.1 (the
                              # warm-up alone, 256 games, 200 games vs a still evader: 48% at iteration 120 against 40%)
  output_gain: 0.01           # an untrained policy's mean action is almost zero (not a fixed push in some direction):
                              # the first evader is a hovering one and the first pursuers do not fly off
  obs_normalization: true

eval:
  num_games: 500              # scenarios in one batch (Section 4.6: 500 per match-up)
  seed: 12345
