# Learning-benchmark variants for the orbit tasks, each naming only what it changes from the task file:
#   python train/learn_bench.py --task orbit_2v1 --variants tasks/variants/orbit_recipes.yaml --parallel 2 --out OUT
# or one variant per process: --only NAME, then --collect to build the table and figure from OUT.
- name: task                  # the task file as it is
- name: no_anchors            # plain self-play after the warm-up
  set: [selfplay.anchor_prob=0.0]
- name: no_warmup             # anchors from the first phase, no warm-up
  set: [selfplay.warmup_iterations=0]
- name: adaptive_lr           # RSL-RL's KL-adaptive schedule from 1e-3
  set: [ppo.schedule=adaptive]
- name: flee_anchors          # the pursuers' anchors all fleeing
  set: ["selfplay.pursuer_anchors=[flee]"]
- name: table3_ppo            # Table 3's learner: lr 1e-4, 4 minibatches x 10 epochs, value clipping
  set: [ppo.learning_rate=1.0e-4, ppo.num_mini_batches=4, ppo.num_learning_epochs=10, ppo.use_clipped_value_loss=true]
