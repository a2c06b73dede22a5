#!/usr/bin/env bash
# Learning benchmark for DQN beyond MountainCar (issue 14's table): each env with its tuned config
# (RL Zoo's hyperparameters), 3 seeds (0, 1, 2) in one process (num_seeds=3), JOBS envs at a time.
#   bash benchmarks/learning_dqn_envs.sh [OUT_DIR] [cartpole acrobot ...]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-outputs/benchmarks/dqn_envs}
shift || true
envs=("$@")
[ ${#envs[@]} -gt 0 ] || envs=(cartpole acrobot)
mkdir -p "$out"
for env in "${envs[@]}"; do echo "$env"; done | xargs -P "${JOBS:-2}" -I{} sh -c \
  'env={}; python src/train.py algo=dqn env=$env num_seeds=3 seed=0 trainer.progress_bar=false \
     hydra.run.dir='"$out"'/dqn_$env > '"$out"'/dqn_$env.log 2>&1 && echo "dqn_$env done" || echo "dqn_$env FAILED"'
for env in "${envs[@]}"; do python src/report.py "$out/dqn_$env" > /dev/null && cat "$out/dqn_$env/report.md"; done
