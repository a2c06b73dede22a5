#!/usr/bin/env bash
# Learning benchmark for MountainCar DQN: the faithful tutorial recipe and the `algo=dqn env=mountaincar`
# defaults (the tutorial's training on 4 env copies), seeds 0 1 2, 150,000 gradient steps each,
# JOBS runs at a time (default 2: one per core here; ~40 min in all).
# Each run is a normal run directory; the table is printed by benchmarks/summarize.py.
#   bash benchmarks/learning_dqn_mountaincar.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-outputs/benchmarks/dqn_mountaincar}
for seed in 0 1 2; do
  echo "tutorial $seed experiment=mountaincar_dqn_tutorial"
  echo "defaults $seed algo=dqn env=mountaincar"
done | bash benchmarks/run_parallel.sh "$out"
python benchmarks/summarize.py "$out"/tutorial "$out"/defaults
