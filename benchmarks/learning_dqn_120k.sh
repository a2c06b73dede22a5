#!/usr/bin/env bash
# Learning benchmark for MountainCar DQN in 120k env steps (issue 14; docs/algorithms/dqn.md "MountainCar
# in 120k env steps: `experiment=mountaincar_dqn_120k`" and "Reward shaping: the tutorial's bonus
# against potential-based"): each row one process with all its members, JOBS rows at a time.
#   bash benchmarks/learning_dqn_120k.sh [OUT_DIR] [row ...]
# rows: recipe (seeds 0-4), fresh (seeds 100-104), one_step, potential, no_shaping, rainbow (seeds 0-2),
#       defaults_potential, defaults_no_shaping (the defaults' 600k frames, seeds 0-2),
#       and Rainbow's parts one at a time on the recipe (seeds 0-2): double, dueling, prioritized, c51, noisy
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-outputs/benchmarks/dqn_120k}
shift || true
rows=("$@")
[ ${#rows[@]} -gt 0 ] || rows=(recipe fresh one_step potential no_shaping rainbow)
declare -A args=(
  [recipe]="experiment=mountaincar_dqn_120k num_seeds=5"
  [fresh]="experiment=mountaincar_dqn_120k num_seeds=5 seed=100"
  [one_step]="experiment=mountaincar_dqn_120k num_seeds=5 algo.n_steps=1"
  [potential]="experiment=mountaincar_dqn_120k num_seeds=3 env.reward_shaping.form=potential"
  [no_shaping]="experiment=mountaincar_dqn_120k num_seeds=3 env.reward_shaping=null"
  [rainbow]="experiment=mountaincar_rainbow num_seeds=3"
  [defaults_potential]="algo=dqn env=mountaincar num_seeds=3 env.reward_shaping.form=potential"
  [defaults_no_shaping]="algo=dqn env=mountaincar num_seeds=3 env.reward_shaping=null"
  [double]="experiment=mountaincar_dqn_120k num_seeds=3 algo.double_dqn=true"
  [dueling]="experiment=mountaincar_dqn_120k num_seeds=3 algo.q_network.dueling=true"
  [prioritized]="experiment=mountaincar_dqn_120k num_seeds=3 algo.prioritized_replay.enabled=true algo.prioritized_replay.alpha=0.5"
  [c51]="experiment=mountaincar_dqn_120k num_seeds=3 algo.double_dqn=true algo.distributional.enabled=true algo.distributional.v_min=-50.0 algo.distributional.v_max=0.0"
  [noisy]="experiment=mountaincar_dqn_120k num_seeds=3 algo.q_network.noisy=true algo.exploration.eps_init=0.0 algo.exploration.eps_end=0.0"
)
mkdir -p "$out"
for row in "${rows[@]}"; do echo "$row ${args[$row]}"; done | xargs -P "${JOBS:-2}" -L 1 sh -c \
  'row=$0; python src/train.py "$@" trainer.progress_bar=false hydra.run.dir='"$out"'/$row \
     > '"$out"'/$row.log 2>&1 && echo "$row done" || echo "$row FAILED"'
for row in "${rows[@]}"; do python src/report.py "$out/$row" > /dev/null && tail -n 1 "$out/$row/report.md"; done
