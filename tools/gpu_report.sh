#!/usr/bin/env bash
# Device: the orbit_2v1 ablation runs (Table 5) at GPU size, then the evaluation report.
set -uo pipefail
bash .device/part2/install.sh >/dev/null 2>&1 || exit 3
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
R=/tmp/abl; mkdir -p $R
for ab in full baseline cl pred; do
  timeout 95 python3 train/run.py --task orbit_2v1 --device cuda:0 --ablation $ab --num_games 16384 --phases 8 --iterations 10 \
     --set curriculum.episodes=300000 --log_dir $R --run_name $ab 2>&1 | grep -E "phase 8/8|done in|error" | tail -2 | tee -a $OUT/train.log
done
timeout 75 python3 train/eval.py --device cuda:0 --ablation $R/baseline $R/cl $R/pred $R/full --ablation_evader $R/full --report $OUT/abl 2>&1 | tail -30 | tee $OUT/eval_abl.log
timeout 85 python3 train/eval.py --device cuda:0 --pursuers full=$R/full baseline=$R/baseline ref:guidance --evaders full=$R/full baseline=$R/baseline ref:flee --perturbation 0.05 --curves $R/full --report $OUT/main 2>&1 | tail -40 | tee $OUT/eval_main.log
