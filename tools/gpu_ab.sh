set -uo pipefail
bash .device/part2/install.sh >/dev/null 2>&1 || exit 3
export PYTHONPATH=/tmp/site PYTHONUNBUFFERED=1
python3 tools/gpu_ab.py $PWD/tools/ab_old 2>&1 | grep game-steps
python3 tools/gpu_ab.py $PWD 2>&1 | grep game-steps
python3 tools/gpu_ab.py $PWD/tools/ab_old 2>&1 | grep game-steps
