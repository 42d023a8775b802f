#!/usr/bin/env bash
# Device call B: train training variants concurrently on one GPU at the CPU run's size (512 games,
# the task's phases x iterations, curriculum N 8000), then evaluate every run's pursuer snapshots
# against fixed evaders (tools/snapshot_eval.py). Variants: one line "name|task|train/run.py args"
# in the file $1. Writes $OUT/sweep.jsonl and $OUT/train_tails.log.
set -uo pipefail
bash .device/part2/install.sh >/dev/null || exit 3
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1
nvidia-smi --query-gpu=name --format=csv,noheader | tee $OUT/gpu.txt
TRAIN_LIMIT=${TRAIN_LIMIT:-330}
mkdir -p /tmp/runs /tmp/logs
while IFS='|' read -r name task args; do
  [[ -z "$name" || "$name" == \#* ]] && continue
  timeout $TRAIN_LIMIT python3 train/run.py --task $task --device cuda:0 --num_games 512 --set curriculum.episodes=8000 \
      --log_dir /tmp/runs --run_name $name $args > /tmp/logs/$name.log 2>&1 &
done < "$1"
wait
for f in /tmp/logs/*.log; do echo "== $f"; grep -v "^Module\|^Warp\|^   " $f | tail -4; done > $OUT/train_tails.log
cat $OUT/train_tails.log | cut -c1-220
pids=()
for d in /tmp/runs/*; do
  timeout 200 python3 tools/snapshot_eval.py $d --evaders ref:idle ref:flee final --num_games 500 --device cuda:0 \
      --out $OUT/sweep.jsonl > /tmp/logs/eval_$(basename $d).log 2>&1 &
done
wait
python3 - <<'PY'
import json, os, collections
rows = [json.loads(l) for l in open(os.path.join(os.environ["OUT"], "sweep.jsonl"))]
t = collections.defaultdict(dict)
for r in rows:
    t[(r["run"], r["evader"])][r["snapshot"][6:9]] = f'{100*r["success_rate"]:.0f}/{100*r["rate_pursuer_crash"]:.0f}/{r["final_distance"]:.0f}'
for k in sorted(t):
    print(f"{k[0]:>12} {k[1]:>9}", "  ".join(f"{p}:{v}" for p, v in sorted(t[k].items())))
PY
