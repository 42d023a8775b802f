# Multi-drone pursuit-evasion among static spherical obstacles, 2 pursuers vs 1 evader: the paper's
# Section 4.6.6 / Table 13 obstacle-rich variant of drone_2v1. It inherits every value of drone_2v1.yaml
# (base: below; the game, the arena, the rewards, the curriculum and the learner, each with its reason and
# units there) and sets only the obstacles and what they change.
# Touching an obstacle ends the game as a loss for the side that touched it; every agent's observation gains
# the vector to the nearest obstacle surface and its distance, and R_obstacle = -c exp(-d_obs/scale)
# is added to every agent's reward (DESIGN.md "Drone game").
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
base: drone_2v1
task: drone_2v1_obstacles
description: 2 pursuer drones vs 1 evader drone among 6 spherical obstacles (paper Section 4.6.6, Table 13)

game:
  safety_filter: false        # drone_2v1's filter, off among obstacles. A/B (one H200, CUDA sizes, seed 0, beside two runs):
                              # with it a fresh evader beat the final pursuers in 93.0% of 1000 games at the CPU budget's size
                              # (40 it x 512 games) and 99.6% at the GPU budget (200 it x 16,384), nearly all by time-outs
                              # (hiding behind spheres while the filter slows the chase), against 41.4% without it on the CPU.
                              # The scripted teacher behind it (2-core CPU, 40 it x 512): 0.0%, every fresh evader caught, so
                              # the hiding is the learned approach's; the teacher-30 pursuers below behind it at evaluation
                              # only: 97.4%, time-outs (BENCHMARKS.md, "Among obstacles: a firmer teacher"). Trained behind it
                              # (2-core CPU, seed 0) with teacher terms 30 / 300: no crashes, own evader caught 99.6 / 100%, but
                              # the fresh evader wins 74.9 / 77.1% by time-outs 3-7 m off, 34.8 / 52.3% with drone.tail_speed 2.5
                              # added at evaluation only. With drone_2v1's whole recipe (this filter, the cone below and
                              # ref:charge among the anchors; one H200, CUDA sizes, 1000 games; docs/exploit_drone_gpu,
                              # obstacles/): a fresh evader of the CPU budget's size 68.0% at teacher 3; at teacher 30 67.4%
                              # (seed 1) and 0.0% (seed 0, whose learner flew out of the arena) but 98.9% at the GPU budget,
                              # every win a time-out 7-11 m off among the spheres: off

drone:
  tail_speed: 0.0             # drone_2v1's slow-evader cone, off here: not trained with on the CPU among obstacles; on one H100 (CUDA
                              # sizes, seed 0) with the filter a fresh evader still hid among the spheres (99.9% at 200 it); at
                              # evaluation only, for pursuers trained behind the filter without it, it cut a fresh evader's wins
                              # from 74.9% to 34.8% (teacher term 30, 2-core CPU); trained with the filter and ref:charge
                              # too (game.safety_filter above) a fresh evader still wins 67-99%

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

rewards:                      # drone_2v1's, except
  crash_penalty: 0.0          # extra terminal penalty for collisions and crashes (not in the paper; drone_2v1: 400): none. The fault rule
                              # alone makes a crash worse than any continuing play. With the error cap at 60 a crash cost
                              # about -550 at 100 against a capture's +200, and the pursuers hung back (0% captures). With
                              # the cap at 12 (2-core CPU, the default run, 500 games, idle / flee / own evader):
                              # 0: 52.4 / 29.2 / 6.8% (this file before the imitation stage); 100: 6.6 / 0.0 / 0.0% at
                              # iteration 265 of 310 (its warm-up won 29% of its games at the end against 52% at 0)
  terminal_error_max: 12.0    # failure branch -psi min(err, 12): the worst time-out costs 60, and by the fault rule a crash
                              # costs 60 + c per decision left. 12 is the error of pursuers still at their start (112 m:
                              # 0.5 * 107 / 5 + 0.5 * 3 = 12.2), so every time-out nearer than that is priced as before.
                              # CPU A/B, the warm-up alone for 120 iterations (256 games, the spheres at full size from iteration
                              # 73; 200 games vs a still evader): the former 60 with crash_penalty 100, c 1, scale 1 m:
                              # 0.0%; 12 with crash_penalty 0, c 0.2, scale 3 m: 40.0% (893 s, two runs at once)
  # drone_2v1's note on psi 5 holds; here the time-out penalty stays within [-60, 0] (the error cap) and any
  # crash costs more.

curriculum:
  until: 0.2                  # the cone and the obstacles are final at the end of the pursuers' warm-up (40 of 200
                              # iterations); self-play trains at what is evaluated. drone_2v1 reaches its final cone
                              # at 0.25: here the growing spheres need the time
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
  phases: 8                   # self-play phases after the warm-up, alternating evader / pursuer
  iterations: 20              # PPO iterations per phase: 40 + 8 x 20 = 200 in all, after 40 imitation rollouts
  cuda:
    phases: 8                 # as the CPU run
    iterations: 20            # as the CPU run (200 updates in all): the larger batch makes each update better, not more.
                              # On an H100 at today's defaults (a12b996b08a2, 2026-12-24): 633 s of training beside the
                              # drone_2v1 run, 99.2 / 99.2 / 98.8% (still / ref:flee / own final evader, 500 games;
                              # ref:guidance 98.6 / 97.6 / 98.4%, docs/drone_2v1_obstacles_gpu); with the MLP pursuers
                              # before residual_scale, 357 s and 95.0 / 93.2 / 86.2%

selfplay:
  pursuer_anchors: [idle, idle, flee]  # drone_2v1's before its charging evader (ref:charge ignores the spheres: it ends 17% of
                              # its games in one). With it, the filter and the cone (one H200): no better (game.safety_filter)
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
  imitation_teacher: guidance(mates=true)  # ref:guidance of this task (the pure pursuit with avoidance of the file's head)
                              # that also brakes and slides round the other pursuer's d_safe_pp sphere, as drone_2v1's.
                              # With plain ref:guidance as the teacher a fresh evader of 40 iterations (512 games, 1000
                              # scored) beat the final pursuers in 99.8% of games, almost all by leading them into each
                              # other (their own evader: 18.4%); with this one 41.4% (own evader 17.5%), the same captures
                              # (still / ref:flee / own final evader 91.8 / 88.5 / 81.8% against 92.2 / 86.0 / 81.4%,
                              # 1000 games). The scripted laws themselves: 1.7% (plain) and 0.9% (mates), no better than
                              # an untrained evader (2-core CPU, 2026-12-21, seed 0, 2073 s and 2410 s of training beside
                              # other runs)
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
                              # run alone (2-core CPU, docs/drone_2v1_obstacles_cpu) 91.6 / 89.2 / 83.4% in 1828 s.
                              # At 30 for a whole run (2026-12-24, 3594 s beside another run, 1000 games): 95.8 / 92.8 /
                              # 93.7%, but a fresh evader of 40 iterations won 99.7%, by leading them into the spheres
                              # or the ground (99.3% crashes), against 41.4% at 3

ppo:
  learning_rate: 1.0e-4       # Table 3's: PPO refines the cloned pursuers (selfplay.imitation_iterations) instead of learning
                              # from scratch. At 1e-3 (drone_2v1's) the first update moved the cloned mean action by more
                              # than 1, the action's norm limit (its surrogate loss rose to +0.2), and the warm-up's
                              # captures of still evaders fell from 77% to 0% in 15 iterations (256 games, 2-core CPU);
                              # at 3e-4: 64.5% after 20 iterations, 59.5% after 40; at 1e-4: 76.0% and 70.5%. drone_2v1
                              # learns from scratch at 1e-3; 1e-4 there "moved the 512-game CPU run's policies too little"

policy:
  init_std: 0.1               # drone_2v1's (its reason there). Tried here: 0.3, for more exploration around the spheres
                              # (2-core CPU, 500 games, idle / flee / own evader): the default run 38.6 / 42.2 / 0.8%
                              # against 52.4 / 29.2 / 6.8% at 0.1 (the warm-up alone, 256 games, 200 games vs a still
                              # evader: 48% at iteration 120 against 40%)
  residual_scale: 0.5         # the pursuers fly selfplay.imitation_teacher's command plus 0.5 x tanh(MLP) (pewarp/rl/residual.py):
                              # PPO learns a bounded correction of the law instead of replacing it. With the MLP alone (0) a
                              # fresh evader of 40 iterations beat the final pursuers in 41.4% of games (2-core CPU, the
                              # teacher itself 0.9%, the plain avoiding pursuit 1.7%). Screen (one H200, CUDA sizes, seed 0,
                              # four runs side by side, 741-789 s each; fresh evader 40 it x 512 games / 200 it x 16,384,
                              # 1000 scored games): 0.2: 0.7% / 66.0% (time-outs 9 m off, 14.9% pursuer crashes); 0.5: 0.9% /
                              # 0.9%; 1.0: 1.1% / -; 0.2 without the teacher term: 1.3% / -. Captures own / ref:flee / still at
                              # 0.5: 99.0 / 98.9 / 98.7% (ref:guidance on the same games 98.1 / 97.1 / 98.1%). At 0.5 on the
                              # 2-core CPU (seed 0, 5013 s beside other jobs): a fresh evader of 40 it 0.9% [0.5, 1.7], captures
                              # own / ref:flee / still 98.1 / 98.0 / 98.6% (ref:guidance 97.0 / 97.1 / 98.1%), the final evader
                              # leaves the arena in 1.3% (BENCHMARKS.md, "Among obstacles: the residual pursuer"). With the
                              # law's aim points held inside every cone (its warm-up then keeps the captures; 1674 s beside
                              # another run): 0.4% [0.2, 1.0], captures 99.1 / 98.1 / 98.4%, exits 0.0%; seed 1: 0.5%, 99.7 / 97.8 / 98.2%
