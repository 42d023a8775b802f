# League self-play variants for drone_2v1 (exploitability A/B), each naming only what it changes:
#   python train/learn_bench.py --task drone_2v1 --variants tasks/variants/drone_league.yaml --exploit_every 1000 \
#       --parallel 2 --out OUT
- name: task                  # the task file as it is
- name: mates                 # the teacher (pure pursuit) gives way to the other pursuer: brake and slide round its
                              # safety sphere
  set: ["selfplay.imitation_teacher=guidance(mates=true)"]
- name: mates_xp              # the same, and a fresh pursuer exploiter (with the teacher) after every second evader
                              # phase; the evader meets the pursuer pool on 8 slots (a quarter the latest main)
  set: ["selfplay.imitation_teacher=guidance(mates=true)", selfplay.exploiter_iterations=20,
        "selfplay.exploiter_sides=[pursuer]", selfplay.exploiter_every=2, selfplay.pool_slots=8,
        selfplay.latest_prob=0.25, selfplay.opponent_sampling=pfsp]
