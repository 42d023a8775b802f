# Orbital pursuit-evasion near GEO, 3 pursuers vs 1 evader (Section 4.5): orbit_2v1 with a third pursuer.
# It inherits every value of orbit_2v1.yaml (base: below; the Table 2 scenario, Table 3 rewards, Table 4
# curriculum, the learner and the self-play schedule, each with its reason there) and sets only what differs.
base: orbit_2v1
task: orbit_3v1
description: 3 pursuers vs 1 evader near GEO (paper Section 4.5)

game:
  num_pursuers: 3

ppo:
  num_mini_batches: 16        # 4,800 (pursuers) / 1,600 (evader) samples each on the CPU; Table 3's 128 suits one env
