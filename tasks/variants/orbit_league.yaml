# League self-play variants for the orbit tasks (exploitability A/B), each naming only what it changes:
#   python train/learn_bench.py --task orbit_2v1 --variants tasks/variants/orbit_league.yaml --exploit_every 80 \
#       --parallel 2 --out OUT
- name: task                  # the task file as it is
- name: exploiters            # a fresh evader exploiter (40 it) after the warm-up and every pursuer phase, the pursuers
                              # meet the evader pool on 8 slots (half the latest main, half PFSP-drawn)
  set: [selfplay.exploiter_iterations=40, "selfplay.exploiter_sides=[evader]", selfplay.pool_slots=8,
        selfplay.latest_prob=0.5, selfplay.opponent_sampling=pfsp]
- name: exploiters_pool75     # the same, with three quarters of the pool's games against older snapshots and exploiters
  set: [selfplay.exploiter_iterations=40, "selfplay.exploiter_sides=[evader]", selfplay.pool_slots=8,
        selfplay.latest_prob=0.25, selfplay.opponent_sampling=pfsp]
- name: teacher               # CW guidance (its aim points spread by the observed team) kept in the pursuers' PPO loss
  set: [selfplay.teacher_loss_coef=1.0, "selfplay.imitation_teacher=cw(aim_by=team)"]
- name: teacher_exploiters    # the teacher and the exploiters_pool75 league together
  set: [selfplay.teacher_loss_coef=1.0, "selfplay.imitation_teacher=cw(aim_by=team)", selfplay.exploiter_iterations=40,
        "selfplay.exploiter_sides=[evader]", selfplay.pool_slots=8, selfplay.latest_prob=0.25,
        selfplay.opponent_sampling=pfsp]
