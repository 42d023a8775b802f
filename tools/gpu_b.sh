#!/usr/bin/env bash
# Device call B: install, CUDA tests, benchmarks of orbit_3v1 and drone_2v1.
set -uo pipefail
bash .device/part2/install.sh || exit 3
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv | tee $OUT/gpu.txt
python3 tools/gpu_check.py 2>&1 | tee $OUT/gpu_check.log
timeout 200 python3 -m pytest -q -k "cuda and not cpu" tests/ 2>&1 | tail -25 | tee $OUT/pytest_cuda.log
timeout 150 python3 train/bench.py --task orbit_3v1 --device cuda:0 --json $OUT/bench_orbit_3v1.json 2>&1 | tee $OUT/bench_orbit.log
timeout 100 python3 train/bench.py --task drone_2v1 --device cuda:0 --skip-compile --json $OUT/bench_drone_2v1.json 2>&1 | tee $OUT/bench_drone.log
