# Multi-drone pursuit-evasion, 2 pursuers vs 1 evader: the paper's Section 4.6 / Table 10 scenario
# with the Table 3 rewards and a drone-scaled curriculum (DESIGN.md "Drone game"). Point masses in a
# fixed local frame, x and y horizontal, z up, the ground at z = 0. Distances in m, times in s,
# speeds in m/s, accelerations in m/s^2, angles in degrees.
#
# Balance (checked with scripted policies through the engine, 1000 games each, final cone, seed 1):
# with zero actions nobody moves and every game times out (0% capture). Against a still evader,
# pursuit (full thrust or a velocity command at the evader, or to a point behind it on the cone
# axis, with pursuer-pursuer separation) captures 92-100% in 10.9-11.3 s (paper Table 12: 12.8 s).
# Both sides have the same top speed, so a fleeing evader is caught only when cornered at the arena
# walls, late (23-28 s): 80-91% capture against an inverse-square repulsion flee, 0-60% against a
# 1-4 s look-ahead flee; an evader running straight away flies into a wall (~100% evader crash).
# Neither side always wins, so Table 10 is kept as it is; the 30 s horizon binds against a fleeing
# evader. Those figures were taken at 0.1 s decisions; at this file's 0.2 s decisions (eval seed 12345,
# 500 games) pure pursuit (ref:guidance) captures 99.4% of a still evader in 11 s and 96.8% of ref:flee
# in 19 s, and 98.6% of ref:flee in 18 s with the evader limited to 7 m/s as below (learned evaders,
# unlike ref:flee, are not cornered: see drone.evader_speed_max). Changes from DESIGN.md's starting
# points, each explained where it is set: the decision interval, the evader's speed limit, rewards.k_L,
# beta, psi, crash_penalty, the t_p curriculum and N, the fallback axis, and the learner's
# settings (self-play mode, learning rate, gamma, value clipping, reward scale, initial std, output gain and the
# residual pursuers).
task: drone_2v1
domain: drone
description: 2 pursuer drones vs 1 evader drone (paper Section 4.6, Table 10)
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
  safety_filter: true         # the pursuers fly behind a safety filter (DESIGN.md, Drone game): every command loses what would
                              # close on the evader's or the teammate's safety sphere, the walls or the ground faster than half
                              # the authority can stop 1 m short. Without it every learned and scripted pursuer lost to a fresh
                              # evader by collisions and crashes. A/B, seed 0, 1000 games (BENCHMARKS.md, "safety filter"):
                              # 2-core CPU, fresh evader at 40 it 11.4% -> 0.0%, the gauntlet's worst 52.6% -> 93.6% (captures
                              # of plain PPO's / seed 1's evader 52.9 / 20.2% -> 93.5 / 58.0%); one H200 at the cuda sizes,
                              # fresh evader at 200 it x 16,384 100% -> 0.0%, captures 65.3 / 35.3% -> 100 / 89.2%. Its own
                              # final evader now escapes it by time-outs (CPU 91.6%, H200 43.4%), facing the chasers close by
                              # Seed 1 (CPU): no faults either, but a fresh evader at 40 it wins 99.9% by time-outs: the
                              # filter removes the fault exploits, not yet the standoff's
  safety_brake_frac: 0.5      # the braking it reserves: half of a_max. From a screen of the rule's prototype (a wrapper on the
                              # CPU-trained pursuers' commands at evaluation, 500 games of seed 1's evader): braking at 0.8
                              # there left 12% ground crashes, at 0.5 under 1%
  safety_margin: 1.0          # [m] stop this far outside a safety sphere or a face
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
  tail_speed: 2.5             # [m/s] below it the capture cone widens, linearly in the speed, to a sphere at rest (DESIGN.md,
                              # Drone game: a slow evader has no tail; at 2.5 m/s its tail swings at most ~23 deg, half the
                              # cone, in a decision). Without it the self-play evader behind the safety filter hovered 3 m in
                              # front of its chasers, flicking its tail away: its own pursuers caught it in 8.4% / 14.1% (2-core
                              # CPU, seeds 0 / 1, 1000 games), pure pursuit in 0.4%. With it (the filter's order fixed, league
                              # settings as before, anchors [idle, idle, flee]): 100 / 97.1% and pure pursuit 100%; a fresh
                              # evader at 40 it wins 99.6% / 0.0% (seed 0's by charging the pursuers, which back away in front of it: pure pursuit catches
                              # that evader in 100%), seed 2 0.0% (own evader 100%); on one H100 at 200 it x 16,384 (before the order fix) 100% / 0.0%.
                              # drone_2v1_obstacles keeps it off (not tried there on the CPU)
  evader_net: false           # true: the arena's faces and the ground stop the evader (DESIGN.md, Drone game). Tried against
                              # the evader's exits (19% of games against its own pursuers at the end of the task's former run,
                              # deterministic actions): with the net the evader learned to sit at a wall, where a chasing
                              # pursuer crashes and the tail cone may lie outside the box; by iteration 90 it beat its own
                              # pursuers and pure pursuit in 100% of games (2-core CPU, 500 games). Off; the teacher below
                              # ended the exits instead (0.0% at the end of its run)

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
  crash_penalty: 400.0        # extra terminal penalty when the pursuers collide with each other or crash (not in the paper)
  pe_collision_penalty: 50.0  # the same when a pursuer comes within d_safe_pe = 2 m of the evader. The capture shell
                              # is 2-5 m: at 400 an approach risked twice what a capture pays, and pursuers trained so
                              # stopped about 50 m short of a still evader (docs/drone_2v1_cpu). At 0 (2-core CPU, the 8 x 20
                              # run otherwise, 500 games, idle / flee / own final evader): 99.2 / 71.6 / 0.2%, 99.8% of the
                              # own-evader games timed out 91 m away (the collision is still the fault rule's loss)
  separation_c: 0.0           # R_separation off (DESIGN.md, Rewards), and clearance below. Learned evaders beat these pursuers by
  separation_range: 0.0       # collisions with each other and crashes, faults PPO sees only in the games they end. A/B (2-core CPU,
  clearance_c: 0.0            # seed 0 unless named, one run each, 1214-2698 s beside one or two runs; captures of 1000 games of
  clearance_range: 0.0        # plain PPO's / seed 1's gauntlet evaders, then a fresh evader's win rate at 40 iterations): task
                              # defaults 52.9 / 20.2%, 11.4%; separation 1 within 8 m: 91.2 / 97.6%, 100% (pursuer crashes at 10
                              # s, 18 m short), seed 1: 81.6 / 0.0%, 100%; 2 within 12 m: 92.6 / 0.0% (56.6% crashes), 0.0%,
                              # seed 1: 69.6 / 76.9%, 93.8%; the same with clearance 1 within 4 m: 18.9 / 39.2% (81%
                              # collisions), seed 1: 0.0 / 0.0%, own evader 68.4%. Every variant still caught 100% of still and
                              # fleeing evaders. Separation removes the collision weakness but three of four runs then gave a
                              # fresh evader 94-100% by crashes, so neither term is on; drone_2v1_obstacles with separation 2 within
                              # 12 m: still / ref:flee / own 93.6 / 90.2 / 89.7% (91.8 / 88.5 / 81.8% without), fresh evader
                              # 43.2% (41.4% without; now 38% crashes)
  terminal_error_max: 60.0    # failure branch -psi min(err, 60): the fault rule's bound on the worst terminal value;
                              # inside the arena err <= 0.5 * 566 m / 5 m + 0.5 * 3 = 58, so the cap never binds.
                              # drone_2v1_obstacles caps it at 12 (crashes far cheaper); here that lost the own evader
                              # (2-core CPU, the default run, 500 games, idle / flee / own): 60 with crash_penalty 400:
                              # 99.0 / 99.2 / 29.6%; 12 with 0: 99.2 / 100 / 0.0% (99.8% pursuer crashes: the evader led
                              # them into the walls late in the game, where a crash cost no more than a time-out); 12
                              # with 100: 99.6 / 98.8 / 0.0% (99.4% time-outs 48 m away)
  capture_charge: true        # a captured evader also pays F_e per decision left (DESIGN.md, the fault rule): without it an
                              # evader that cannot escape is paid for a quick capture, and the learned one surrendered, caught
                              # after 11 s like a still evader (ref:flee: 18 s); with it (2-core CPU, the default run otherwise,
                              # 500 games) it lasted 21 s, pure pursuit caught it in 57.6% of games (17.0% it left the arena,
                              # 25.4% pursuit crashed), and the run's own pursuers still caught 95.6% of it, 99.8% of ref:flee
  evader_fault_penalty: 200.0 # = phi. Under the charge a fault costs the evader only one decision's F_e more than a capture,
                              # and learners took it: the run above left the arena in 3.4% of games against its own pursuers;
                              # orbit_2v1 with the charge alone (H200, 16,384 games) in 34.9% against ref:guidance, 0.1% with 200.
                              # This file with both (reproduce.py, 2-core CPU, two runs at once, 2148 s): pursuers capture
                              # 100 / 100 / 81.0% of still / ref:flee / own evaders, pure pursuit 84.2% of that evader; it
                              # still leaves the arena in 19.0% / 12.6% of those games, fleeing straight at a wall (open)
  # Why psi 5 and not Table 3's 100: the failure branch of R_terminal scales with (|r| - L) / L, and
  # with L = 5 m an evader 300 m away makes it about -psi * 30. At psi = 100 that is -3000 for
  # playing to t_f, far worse than crashing into the ground at once (-psi * ~10 - crash_penalty),
  # and the trained pursuers did exactly that (99% ground crashes within 3 s, seen in evaluation).
  # At psi = 5 the timeout penalty stays within ~[-300, 0] and any crash costs more.

curriculum:                   # linear over the run's PPO iterations (DESIGN.md drone column)
  enabled: true
  by: iterations              # moved by the run's iterations: the cone is final after the first quarter of the
  until: 0.25                 # run (iteration 50 of 200: the warm-up's 40 and the first evader phase), and the rest
                              # trains at the cone it is evaluated at. By games (N = 8,000) the cone depended on how long the games lasted; the
                              # paper: 60,000 episodes of one env
  episodes: 8000              # N games ended across the batch, used only with by: games
  L: [10.0, 5.0]              # [m] initial, final generatrix length (Table 10: final 5 m)
  theta: [90.0, 45.0]         # [deg] initial, final half-angle (Table 10: final 45 deg)
  tp: [2.0, 4.0]              # [s] prediction horizon, 10 -> 20 integration steps (DESIGN.md: 0.5 -> 1.0 s). The
                              # prediction r + v t_p is what makes R_pred reward the velocity towards the target;
                              # at 1 s a drone at 10 m/s moves its prediction by 10 m, small next to a 112 m gap.

train:
  num_games: 512              # games stepped in parallel (CPU default; use --num_games 16384+ on a GPU)
  num_steps_per_env: 50       # decisions per rollout per game
  phases: 16                  # self-play phases after the warm-up, alternating evader / pursuer
  iterations: 10              # PPO iterations per phase: 40 + 16 x 10 = 200 in all (1839 s on one core of the 2-core CPU
                              # beside another run, 512 games). Shorter phases won (2-core CPU, seed 0, 500 games, idle / flee / own final
                              # evader): 16 x 10: 99.4 / 84.4 / 44.0% (53% time-outs 37 m away); 8 x 20: 99.0 / 99.2 / 29.6%;
                              # 4 x 40: 99.0 / 99.4 / 16.0% (76.6% time-outs 32 m away). Not robust: seed 1 at 16 x 10 gave
                              # 99.8 / 39.0 / 0.0% (97% time-outs 289 m away: its evader flew off, which pure pursuit caught
                              # 97% of the time, and its pursuers did not follow); 8 x 20 at seed 1: 100 / 0.0 / 3.0%, so
                              # 16 x 10 is kept: ahead at seed 0, level or ahead at seed 1. What I believe does it at
                              # seed 0: each side meets an opponent that had only 10 iterations to exploit its latest self, so the last
                              # pursuers face the final evader's first answer to them, not a counter-strategy honed for
                              # 20-40 iterations. That evader is no pushover: pure pursuit catches it in 36.8% of games (63.2%
                              # end in a collision; 60.4% for the 8 x 20 run's evader). Seed 2 at 16 x 10: 89.6 / 90.0 / 0.2%
                              # (99% time-outs 39 m away; pure pursuit caught that evader in 97%): the own-evader target is
                              # met at one seed of three. Also tried at seed 0 (2026-12-17): 40 rollouts of pure pursuit
                              # cloned first (selfplay.imitation_iterations=40, as drone_2v1_obstacles) with lr 1e-4, a
                              # 40-iteration warm-up and curriculum.until 0.2 (200 iterations, 2113 s beside another run):
                              # 99.8 / 99.0 / 0.0% (99.4% time-outs 81 m away; pure pursuit caught that evader in 97%)
  save_interval: 5            # [iterations] checkpoint period inside a phase
  cuda:                       # what a CUDA device uses instead (stated here: a task has no hidden GPU default)
    num_games: 16384          # 32x the CPU run's 512 games: each PPO update averages over 32x as many games
    phases: 8                 # 8 x 20 (200 updates in all, as the CPU run's 40 + 16 x 10): on an H100, 350 s of training
    iterations: 20            # beside the obstacle run at today's defaults (1426543c7cb5, 2026-12-24), 100 / 100 / 100%
                              # (still / ref:flee / own final evader, 500 games, docs/drone_2v1_gpu; 266 s and the same
                              # captures under the former evader rules); 16 x 10 not tried at this size

selfplay:
  mode: alternating           # alternating | simultaneous (the paper's Algorithm 1). Simultaneous self-play (both sides
                              # learning in every iteration, 4 x 40, no anchors) left pursuers that caught 0-21% of a
                              # still evader (docs of the earlier runs); with a warm-up and scripted anchors each side
                              # learns against opponents that do not move with it
  first_side: pursuer
  latest_prob: 0.8            # the opponent is its latest snapshot with this probability, else an older one
  pool_size: 16               # snapshots kept per side
  opponent_actions: deterministic  # frozen opponents play their mean, as in evaluation
  warmup_iterations: 40       # pursuers against the anchors alone first. With the teacher loss (below) they win 98% of the
                              # warm-up's games from iteration 17. Default runs (2-core CPU, one core each beside another run,
                              # 512 games, seed 0, 500 eval games, still / ref:flee / own final evader): 150 iterations,
                              # 98.6 / 97.2 / 82.0% in 4252 s; 40: 98.4 / 96.6 / 73.2% in 1839 s; 40 with the teacher's aim
                              # points spread by the observed team (pewarp/opponents.py aim_points, today's): 100 / 100 / 99.8%
                              # in 1954 s (that evader is caught as fast as a still one, docs/DESIGN.md "Open" under Rewards).
                              # H100, the cuda sizes below: 100 / 100 / 100% in 266 s. Before the teacher loss 150 were needed:
                              # pursuers against a still evader alone (256 games) caught 0% for 45 iterations while they
                              # learned to fly 110 m, then 29% at 60, 57% at 105, 87% at 120, 90% at 135, and a 40-iteration
                              # warm-up ended at 42% of a still evader and 0% of ref:flee
  anchor_prob: 0.5            # half of every self-play phase's games against a scripted opponent. 0.3 (more games against the
                              # learned evader) was worse (2-core CPU, the default run otherwise, 500 games, idle / flee / own
                              # final evader): 88.2 / 76.8 / 0.2% (99.6% time-outs 55 m away) against 99.0 / 99.2 / 29.6%
  pursuer_anchors: [idle, flee, charge]  # still, fleeing and charging evaders in equal shares. ref:charge flies at the
                              # nearest pursuer and stands off 3 m from it: a fresh evader at 40 it had beaten seed 0's
                              # pursuers (then [idle, idle, flee]) in 99.6% of games so, and they backed away in front of
                              # it while pure pursuit slid round it. A/B (2026-12-23, 1000 games; then [idle, idle, flee]):
                              # 2-core CPU, seeds 0 / 1 / 2, fresh evader at 40 it x 512: 0.0 / 0.0 / 0.0 (99.6 / 0.0 /
                              # 0.0%); own final evader caught 99.9 / 100 / 100%, it leaves the arena 0.0%; the seeds'
                              # pursuers catch each other's evaders in 79.9-100% (the rest exits). One H200 at the cuda
                              # sizes, fresh evader at 200 it x 16,384: seeds 0 / 1 0.0 / 100% (time-outs 5.4 m off; the
                              # old anchors' seed 0: 0.0%); held out there the old anchors' seed 0 caught the new seed 1's evader in 1.3% (the charge), the
                              # new pursuers every other run's evader in 95.4-100%. With the law's aim points held inside
                              # every cone (2026-12-25, 2-core AVX-512 CPU): seeds 0 / 1 0.0 / 83.7% (time-outs 3.5 m off;
                              # seed 1 before that fix on the same machine 0.0%; seeds 2 / 3 97.2 / 99.5%): the anchor alone
                              # did not close the charge's standoff; the residual pursuers (policy.residual_scale) do.
                              # Before: two thirds still, one third fleeing (a fleeing evader is the easier one here,
                              # cornered at the walls; 96-97% of ref:flee after a 100-iteration warm-up with a third
                              # still evaders, which still caught 0-3% of a still one). The learned evader then
                              # beat the pursuers (0% own) by playing what they had not learned
  evader_anchors: [guidance, idle]  # pure pursuit, the strongest pursuer the evader is judged against, and pursuers
                              # that do nothing (an evader that only meets chasers may fly out of the arena when nobody chases)
  teacher_loss_coef: 3.0      # pure pursuit's action (selfplay.imitation_teacher: guidance) at the pursuers' own states in every
                              # pursuer update's PPO loss, held for the run (DESIGN.md "Self-play", Teacher loss; no imitation
                              # stage). 2-core CPU, the default run otherwise, 500 games, still / ref:flee / own final evader:
                              # seed 0: 98.6 / 97.2 / 82.0% (99.4 / 84.4 / 44.0% without); seed 1: 98.6 / 96.6 / 96.0% (99.8 /
                              # 39.0 / 0.0% without). Both learned evaders lead pure pursuit into collisions (pure pursuit
                              # catches them in 96.2% and 60.2%), the pursuers trained with the term collide in 4-18%: PPO
                              # keeps the teacher's chase and learns what the teacher lacks. These runs had a 150-iteration
                              # warm-up and took 4149-4252 s beside another run (the term then cost two actor passes, now one).
                              # 10 instead of 3 (2026-12-21, seed 0, 2179 s): plain PPO's learned evader (the gauntlet's ppo)
                              # caught in 55.5% against 52.9% of 1000 games, the rest collisions as before: not the lever.
                              # Nor evader exploiters (exploiter_iterations 10, exploiter_sides [evader], every 2, pool_slots
                              # 8, latest_prob 0.25, pfsp; 2073 s): 43.5%. With drone.tail_speed (2026-12-22, exploiter_iterations
                              # 20, the rest as there; 1216-1287 s beside another run): a fresh evader at 40 it wins 0.0% / 98.7%
                              # at seeds 0 / 1 (99.6% / 0.0% without): the seeds swap, no gain, 1.3x the time; off
  imitation_teacher: guidance(mates=true)  # pure pursuit that brakes and slides round the other pursuer's d_safe_pp
                              # sphere. With plain pure pursuit as the teacher a fresh evader trained 40 iterations against
                              # the final pursuers won 100% of games, every one by leading them into each other; with this
                              # one 17.8% (collisions; pure pursuit itself: 89.4%, this law 0.0%). The run (2-core CPU, one
                              # core beside other runs, 2613 s, 500 games): still / ref:flee / own final evader 100 / 100 /
                              # 100%, pure pursuit catches that evader in 100% and it left the arena in none (19% before);
                              # fresh pursuers of 150 iterations beat that evader in 100%, as its own pursuers do
                              # With the arena's faces too (guidance(mates=true,avoid=true): it brakes before the ground and the
                              # walls; 2-core CPU, seed 0, 1809 s beside another run; plain PPO's / seed 1's gauntlet evaders,
                              # then a fresh evader at 40 iterations): 34.3 / 0.0% (collisions), 0.9%; with separation 2
                              # within 12 m as well (1746 s): 22.3 / 28.9%, 100% (this file's: 52.9 / 20.2%, 11.4%). On one
                              # H200 at the cuda sizes the same three gave 65.3 / 35.3, 77.2 / 99.1 and 98.5 / 17.4%
                              # (docs/exploit_drone_gpu): each mends one weakness and keeps another, one seed each

ppo:                          # Table 3
  learning_rate: 1.0e-3       # Table 3: 1e-4, which moved the 512-game CPU run's policies too little in 96 iterations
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
                              # random walk reaches the ground 10 m below in 10-15 s); at 0.1: 71% in the first games
  output_gain: 0.01           # an untrained policy's mean action is almost zero (not a fixed push in some direction):
                              # the first evader is a hovering one and the first pursuers do not fly off
  obs_normalization: true
  residual_scale: 0.5         # the pursuers fly selfplay.imitation_teacher's command plus 0.5 x tanh(MLP) (pewarp/rl/residual.py),
                              # as drone_2v1_obstacles does: PPO learns a bounded correction of the law. With the MLP alone the
                              # charge's standoff came back after the aim-point fix (2-core AVX-512 CPU, fresh evader at 40 it,
                              # 1000 games, seeds 0 / 1 / 2 / 3: 0.0 / 83.7 / 97.2 / 99.5%, time-outs 2.9-3.7 m off). Residual
                              # (BENCHMARKS.md, "drone_2v1: the residual pursuer"): the same CPU, seeds 0 / 1 / 2: 0.0 / 0.0 /
                              # 0.0%, captures of ref:flee, still and ref:charge evaders 99.9-100%; one H100 at the CUDA sizes,
                              # fresh evader at 200 it x 16,384, seeds 0 / 1 / 2: 0.1 / 0.0 / 0.0% (the MLP pursuers, seeds 1 /
                              # 2: 99.2 / 100%). Seed 1's final evader leaves the arena in 15.3% of games (seeds 0 / 2: 0.0%)

eval:
  num_games: 500              # scenarios in one batch (Section 4.6: 500 per match-up)
  seed: 12345
