#!/usr/bin/env bash
# Learning benchmark for PPO and SAC (issue 13's table): each algo/env pair with its tuned config,
# 3 seeds (0, 1, 2) trained together in one process (num_seeds=3), JOBS pairs at a time (default 2:
# one per core here). Pass pair names to run a subset:
#   bash benchmarks/learning_ppo_sac.sh [OUT_DIR] [ppo_cartpole ppo_pendulum sac_pendulum sac_mountaincar_continuous ...]
# Then: python src/report.py OUT_DIR/<pair> for each pair (100 deterministic episodes per member).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-outputs/benchmarks/ppo_sac}
shift || true
pairs=("$@")
[ ${#pairs[@]} -gt 0 ] || pairs=(ppo_cartpole ppo_pendulum sac_pendulum sac_mountaincar_continuous ppo_lunarlander_continuous
  ppo_lunarlander)
mkdir -p "$out"
for pair in "${pairs[@]}"; do echo "$pair"; done | xargs -P "${JOBS:-2}" -I{} sh -c \
  'pair={}; python src/train.py algo=${pair%%_*} env=${pair#*_} num_seeds=3 seed=0 trainer.progress_bar=false \
     hydra.run.dir='"$out"'/$pair > '"$out"'/$pair.log 2>&1 && echo "$pair done" || echo "$pair FAILED"'
for pair in "${pairs[@]}"; do python src/report.py "$out/$pair" > /dev/null && cat "$out/$pair/report/report.md"; done
