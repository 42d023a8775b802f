# Learning-benchmark variants of the evader's terminal rules (DESIGN.md, the fault rule and the capture charge):
#   python train/learn_bench.py --task orbit_2v1 --variants tasks/variants/orbit_rules.yaml --parallel 3 \
#       --device cuda:0 --eval_every 20 --eval_games 1000 --out OUT
- name: task                  # the task file as it is (no capture charge)
- name: capture_charge        # a captured evader pays F_e per decision left
  set: [rewards.capture_charge=true]
- name: charge_penalty        # the charge, and an evader at fault pays phi more
  set: [rewards.capture_charge=true, rewards.evader_fault_penalty=200]
