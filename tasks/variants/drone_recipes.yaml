# Learning-benchmark variants for the drone tasks, each naming only what it changes from the task file:
#   python train/learn_bench.py --task drone_2v1 --variants tasks/variants/drone_recipes.yaml --parallel 2 --out OUT
# Figures: 2-core CPU (the dev machine), 512 training games, final cone, deterministic actions, evaluated
# against a still evader (ref:idle), ref:flee and the run's own evader; runs marked "beside" shared the cores.
- name: task                  # the task file as it is: a 150-iteration warm-up against [idle, idle, flee], then
                              # 16 x 10 alternating phases with half the games against the anchors
- name: phases_8x20           # the former schedule, the same 310 iterations (500 games): seed 0 99.0% still, 99.2%
                              # flee, 29.6% own against 99.4 / 84.4 / 44.0% at 16 x 10; seed 1 100 / 0.0 / 3.0%
                              # against 99.8 / 39.0 / 0.0%
  phases: 8
  iterations: 20
- name: warmup100_third_idle  # warm-up 100 against [idle, flee, flee], 6 x 15 phases (190 iterations, 923 s beside
                              # another run): after the warm-up 0% still / 95.7% flee; at the end 27.7% still,
                              # 98.7% flee, 0% own (the evader learned to beat pursuers that only knew fleeing
                              # targets), learned evader caught by ref:guidance 99%
  set: [selfplay.warmup_iterations=100, "selfplay.pursuer_anchors=[idle, flee, flee]"]
  phases: 6
  iterations: 15
- name: orbit_recipe          # the orbit tasks' schedule (40-iteration warm-up, 8 x 15). One CPU run (505 s alone, 500
                              # games): pursuers 42.4% vs a still evader, 0% vs ref:flee and vs their own evader;
                              # 1.8% crashes, the rest time-outs; pure pursuit 91.8% vs that evader
  set: [selfplay.warmup_iterations=40, "selfplay.pursuer_anchors=[idle, flee, flee]"]
  phases: 8
  iterations: 15
- name: simultaneous          # the former task file: both sides learning in every iteration from the start, no warm-up
                              # or anchors, curriculum by games (docs of the earlier runs: 0-21% of a still evader)
  set: [selfplay.mode=simultaneous, selfplay.warmup_iterations=0, selfplay.anchor_prob=0.0, curriculum.by=games]
  phases: 4
  iterations: 40
