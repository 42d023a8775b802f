# Learning-benchmark variants for the orbit tasks (python train/learn_bench.py --task orbit_2v1 --variants
# tasks/variants/orbit_recipes.yaml). Each names only what it changes from the task file.
- name: task
- name: flee_anchors
  set: [selfplay.anchor_prob=0.5, "selfplay.pursuer_anchors=[flee]"]
- name: mixed_anchors
  set: [selfplay.anchor_prob=0.5, "selfplay.pursuer_anchors=[idle, flee]"]
- name: no_anchors
  set: [selfplay.anchor_prob=0.0]
- name: no_warmup
  set: [selfplay.warmup_iterations=0]
- name: table3_ppo
  set: [ppo.learning_rate=1.0e-4, ppo.schedule=fixed, ppo.use_clipped_value_loss=true, ppo.num_mini_batches=4,
        ppo.num_learning_epochs=10]
