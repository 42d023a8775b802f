set -uo pipefail
# tools/ab_old is the tree to compare with: mkdir -p tools/ab_old && git archive <rev> pewarp tasks | tar -x -C tools/ab_old
bash .device/part2/install.sh >/dev/null 2>&1 || exit 3
export PYTHONPATH=/tmp/site PYTHONUNBUFFERED=1
python3 tools/gpu_ab.py $PWD/tools/ab_old 2>&1 | grep game-steps
python3 tools/gpu_ab.py $PWD 2>&1 | grep game-steps
python3 tools/gpu_ab.py $PWD/tools/ab_old 2>&1 | grep game-steps
