# Held-out gauntlet of orbit_2v1 (pewarp/gauntlet.py): opponents that no training run plays. A training run meets
# only its own pool and the anchors ref:idle, ref:flee and ref:guidance at their default parameters; the scripted
# members below have other parameters, and the learned ones are runs of train/reproduce.py (its --runs folder, given
# to train/eval.py as --gauntlet_runs) that the evaluated runs never trained against.
#   python train/eval.py --pursuers RUN ref:guidance --evaders RUN --gauntlet tasks/gauntlet/orbit_2v1.yaml \
#       --gauntlet_runs runs/reproduce_cpu
# or, training every run it needs first: python train/reproduce.py --device cpu --only gauntlet_orbit_2v1
task: orbit_2v1
description: other seeds and methods, and CW guidance and fleeing with other parameters
members:
  - name: seed1
    run: orbit_2v1_full_s1
    note: the full recipe at seed 1 (Table 5's second full run)
  - name: ppo
    run: orbit_2v1_baseline_s0
    note: plain PPO self-play, Table 5's baseline (no curriculum, no prediction reward)
  - name: sac
    run: orbit_2v1_sac_s0
    note: skrl's SAC on the baseline's settings (the methods report)
  - name: cw_apex
    ref: "ref:guidance(aim_frac=0.3)"
    note: CW guidance aiming at 0.3 L from the evader instead of 0.6 L
  - name: cw_wide
    ref: "ref:guidance(spread=0.8)"
    note: CW guidance spreading the team's aim points to 0.8 of the cone radius (0.35 in training)
  - name: cw_half
    ref: "ref:guidance*0.5"
    note: CW guidance at half its delta-v
  - name: flee_early
    ref: "ref:flee(margin=0.2)"
    note: fleeing that turns back at 0.2 of the keep-in radius (0.5 in training)
  - name: flee_far
    ref: "ref:flee(lookahead=15)"
    note: fleeing that predicts its keep-in offset 15 decisions ahead (6 in training)
  - name: flee_half
    ref: "ref:flee*0.5"
    note: fleeing at half its delta-v
