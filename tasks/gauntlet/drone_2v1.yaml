# Held-out gauntlet of drone_2v1 (pewarp/gauntlet.py): opponents that no training run plays. A training run meets
# only its own pool and the anchors ref:idle, ref:flee, ref:charge and ref:guidance (pure pursuit) at their defaults;
# the scripted members below have other parameters, and the learned ones are runs of train/reproduce.py (its --runs
# folder, given to train/eval.py as --gauntlet_runs) that the evaluated runs never trained against.
#   python train/eval.py --pursuers RUN ref:guidance --evaders RUN --gauntlet tasks/gauntlet/drone_2v1.yaml \
#       --gauntlet_runs runs/reproduce_cpu
# or, training every run it needs first: python train/reproduce.py --device cpu --only gauntlet_drone_2v1
task: drone_2v1
description: other seeds and methods, and pure pursuit and fleeing with other parameters
members:
  - name: seed1
    run: drone_2v1_full_s1
    note: the task's recipe at seed 1 (config 056c0b95bf23, the residual pursuers)
  - name: ppo
    run: drone_2v1_baseline_s0
    note: plain PPO self-play, the baseline ablation (no curriculum, no prediction reward; config 824e4fbf5f76)
  - name: sac
    run: drone_2v1_sac_s0
    note: skrl's SAC on the baseline's settings (the methods report; config 5028a7f15451)
  - name: pursuit_close
    ref: "ref:guidance(aim_frac=0.3)"
    note: pure pursuit aiming 0.3 L behind the evader instead of 0.6 L
  - name: pursuit_narrow
    ref: "ref:guidance(spread=0.3)"
    note: pure pursuit spreading the team's aim points to 0.3 of the cone radius (0.7 in training)
  - name: pursuit_half
    ref: "ref:guidance*0.5"
    note: pure pursuit at half its acceleration
  - name: flee_early
    ref: "ref:flee(margin=0.2)"
    note: fleeing that turns back at 0.2 of the arena's half extent from its centre (0.5 in training)
  - name: flee_far
    ref: "ref:flee(lookahead=15)"
    note: fleeing that predicts its arena offset 15 decisions ahead (6 in training)
  - name: flee_half
    ref: "ref:flee*0.5"
    note: fleeing at half its acceleration
