# Learning-benchmark variants for the drone tasks, each naming only what it changes from the task file:
#   python train/learn_bench.py --task drone_2v1 --variants tasks/variants/drone_recipes.yaml --parallel 2 --out OUT
- name: task                  # the task file as it is (simultaneous self-play, 4 x 40)
- name: orbit_recipe          # the orbit tasks' schedule. One CPU run (2-core dev machine, 505 s alone, 500 games,
                              # final cone): pursuers 42.4% vs a still evader, 0% vs ref:flee and vs their own
                              # evader; 1.8% crashes, the rest time-outs; pure pursuit 91.8% vs that evader
  set: [selfplay.mode=alternating, selfplay.opponent_actions=deterministic, selfplay.warmup_iterations=40,
        selfplay.anchor_prob=0.5, "selfplay.pursuer_anchors=[idle, flee, flee]", "selfplay.evader_anchors=[guidance, idle]",
        curriculum.by=iterations, curriculum.until=0.25, ppo.num_mini_batches=16, ppo.num_learning_epochs=5]
  phases: 8
  iterations: 15
