# Orbital pursuit-evasion near GEO, 3 pursuers vs 1 evader (Section 4.5): orbit_2v1 with a third pursuer.
# It inherits every value of orbit_2v1.yaml (base: below; the Table 2 scenario, Table 3 rewards, Table 4
# curriculum, the learner and the self-play schedule, each with its reason there) and sets only what differs.
base: orbit_2v1
task: orbit_3v1
description: 3 pursuers vs 1 evader near GEO (paper Section 4.5)

game:
  num_pursuers: 3

train:
  phases: 4                   # CPU: 40 + 4 x 15 = 100 PPO iterations (orbit_2v1's 8 x 15 on CUDA). With the CW teacher the
                              # pursuers were not exploitable from early on: a fresh evader of 40 iterations won 0.0% of
                              # 1000 games against the snapshot after 4 phases and 0.0% against the final one of the
                              # 8-phase run (2-core CPU, 512 games; still / ref:flee / own final evader 100 / 100 / 99.6%);
                              # the 8-phase run took 2973 s beside two other jobs, past the main job's 20 minutes. This one:
                              # 1009 s alone, 0.0% to the same attack, 99.9 / 100 / 100% of own / ref:flee / still (1000
                              # games), delta-v 65.6 / 78.4 / 51.7 m/s (CW guidance 66.0 / 84.3 / 48.9), all at beta_fuel 0.
                              # At orbit_2v1's fuel price of 6 charged in full (2043 s beside another job): 0.1% to the attack,
                              # 99.7 / 100 / 99.9%, 61.5 / 73.9 / 48.4 m/s against 65.9 / 84.3 / 48.9. Beyond the evader's burn
                              # (rewards.fuel_beyond_evader; 2742 s beside another job): 0.0%, 99.9 / 100 / 99.9%, 64.2 / 77.2 /
                              # 49.8 m/s against 67.0 / 84.3 / 48.9; at beta_fuel 12 (below; 2942 s, docs/orbit_3v1_cpu): 0.0%

rewards:
  beta_fuel: 12.0             # orbit_2v1's 6 (charged beyond the evader's burn, as here) left a still evader 2% dearer than
                              # CW guidance with three pursuers (2-core CPU, seed 0, 1000 games, own / ref:flee / still: 64.2 /
                              # 77.2 / 49.8 against 67.0 / 84.3 / 48.9 m/s; on one H100 at the cuda sizes 48.8 against 48.9,
                              # and a fresh evader of the GPU budget 0.0%). At 12: 60.7 / 76.8 / 48.3 against 64.8 / 84.3 /
                              # 48.9, captures 100 / 100 / 100%, a fresh evader of 40 iterations 0.0% [0.0, 0.4]. At the GPU
                              # budget (one H200, cuda sizes): 0.3% [0.1, 0.9], 74.3 / 76.5 / 48.2 against 80.9 / 84.2 / 48.9
                              # (BENCHMARKS.md, "The pursuers' fuel price"; docs/exploit_orbit_gpu_cap)
  fuel_cap: 0.0               # no cap: three pursuers hold the GPU attack without one (0.3%, above), and orbit_2v1's cap at
                              # 20 m/s cost them the still column on one H200 (a fresh evader 0.1%, but 82.6 / 79.4 / 50.4
                              # against 87.7 / 84.2 / 48.9); 30 is not yet measured here

ppo:
  num_mini_batches: 16        # 4,800 (pursuers) / 1,600 (evader) samples each on the CPU; Table 3's 128 suits one env
  num_learning_epochs: 4      # orbit_2v1's 5 less one: a fifth less of the pursuers' update, the main job's largest cost, so
                              # that it trains within 20 minutes on the 2-core CPU (alone, two threads, the same hour: 834 s
                              # against 1048 s at 5; 1181-1416 s at 5 on other runs of the day). Its lines (seed 0, 1000 games,
                              # own / ref:flee / still): 2-core CPU, 1626 s beside another job: a fresh evader of 40 it 0.0%
                              # [0.0, 0.4], captures 99.8 / 100 / 99.8%, delta-v 62.7 / 75.9 / 48.6 against CW guidance's 66.6 /
                              # 84.3 / 48.9 (the 834-s run: 0.0%, 59.5 / 75.3 / 47.5 against 64.0 / 84.3 / 48.9); one H200 at
                              # the cuda sizes (351 s beside three runs): the GPU budget's fresh evader 0.1% [0.0, 0.6],
                              # 99.8 / 99.8 / 99.8%, 72.3 / 76.2 / 46.9 against 79.7 / 84.3 / 48.9 (BENCHMARKS.md)
