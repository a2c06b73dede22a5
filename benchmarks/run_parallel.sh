#!/usr/bin/env bash
# Runs src/train.py once per stdin line "<name> <seed> <overrides...>", JOBS at a time (default 2:
# one per core here), each in OUT_DIR/<name>/seed_<seed> with its log beside it.
#   printf '%s\n' "tutorial 0 experiment=mountaincar_dqn_tutorial" | bash benchmarks/run_parallel.sh OUT_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
out=$1
mkdir -p "$out"
xargs -P "${JOBS:-2}" -L 1 sh -c \
  'name=$0 seed=$1; shift; python src/train.py "$@" seed=$seed trainer.progress_bar=false \
     hydra.run.dir='"$out"'/$name/seed_$seed > '"$out"'/$name.$seed.log 2>&1'
