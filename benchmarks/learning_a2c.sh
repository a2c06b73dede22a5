#!/usr/bin/env bash
# Learning benchmark for A2C: the tuned LunarLanderContinuous recipe (5M frames), the report's recipe
# (6000 updates, 2.3M frames) and CartPole (128k frames), seeds 0 1 2, JOBS runs at a time (default 2:
# one per core here). Each run is a normal run directory; the tables come from benchmarks/summarize.py.
#   bash benchmarks/learning_a2c.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-outputs/benchmarks/a2c}
for seed in 0 1 2; do
  echo "lunarlander_a2c $seed experiment=lunarlander_a2c"
  echo "lunarlander_a2c_report $seed experiment=lunarlander_a2c_report"
  echo "cartpole $seed algo=a2c env=cartpole"
done | bash benchmarks/run_parallel.sh "$out"
python benchmarks/summarize.py --reach 200 "$out"/lunarlander_a2c "$out"/lunarlander_a2c_report
python benchmarks/summarize.py --reach 475 "$out"/cartpole
