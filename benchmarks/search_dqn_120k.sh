#!/usr/bin/env bash
# The real search (issue 16; docs/benchmarks.md "Searches: a real one"): 20 trials x 3 members (seeds 0-2) of the
# 120k-step MountainCar recipe, two trial processes at a time; then the best trial's parameters and
# the hand-tuned recipe each re-run on 5 fresh seeds (200-204), one process each, side by side.
#   bash benchmarks/search_dqn_120k.sh [SEARCH_DIR] [OUT_DIR] [extra search overrides ...]
# A search directory that already holds a finished search (result.json) is not searched again; one
# that holds an unfinished study is resumed.
set -euo pipefail
cd "$(dirname "$0")/.."
search=${1:-outputs/searches/mountaincar_dqn_120k}
out=${2:-outputs/benchmarks/search_dqn_120k}
shift 2 || shift $# || true
if [ ! -f "$search/result.json" ]; then
  resume=$([ -f "$search/study.journal" ] && echo search.resume=true || true)
  python src/search.py experiment=mountaincar_dqn_120k_optuna search.dir="$search" $resume "$@"
fi
best=$(python -c "import json; p = json.load(open('$search/result.json'))['best_params']; \
print(' '.join(f'{k}={v}' for k, v in p.items()))")
echo "best: $best"
mkdir -p "$out"
printf '%s\n' "hand_tuned" "searched $best" | xargs -P 2 -L 1 sh -c \
  'row=$0; python src/train.py experiment=mountaincar_dqn_120k "$@" num_seeds=5 seed=200 trainer.progress_bar=false \
     hydra.run.dir='"$out"'/$row > '"$out"'/$row.log 2>&1 && echo "$row done" || echo "$row FAILED"'
for row in hand_tuned searched; do python src/report.py "$out/$row" > /dev/null && tail -n 1 "$out/$row/report.md"; done
