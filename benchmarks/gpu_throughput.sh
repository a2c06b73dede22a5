#!/usr/bin/env bash
# Seed-iterations/s of the DQN MountainCar defaults with num_seeds=K on an accelerator, next to the
# compute floor at the same K (benchmarks/throughput.py --seeds). One short script for the day a GPU
# is lent; it runs on the CPU too, with small K:
#   bash benchmarks/gpu_throughput.sh                      # cuda if present: K = 1 64 256 1024, else cpu: K = 1 4 8
#   DEVICE=cpu KS="1 8" UPDATES=600 bash benchmarks/gpu_throughput.sh
# Budget: under 5 minutes on an H100 for the DQN rows (each compiles the loss once, ~30 s, then UPDATES
# iterations); each PPO row compiles the rollout, GAE and the loss, then runs 40 iterations (2-2.5 min
# on the 2-core CPU box at K = 16 and 64).
set -euo pipefail
cd "$(dirname "$0")/.."
DEVICE=${DEVICE:-$(python -c "import torch; print('cuda' if torch.cuda.is_available() else 'cpu')")}
if [ "$DEVICE" = cpu ]; then KS=${KS:-"1 4 8"}; else KS=${KS:-"1 64 256 1024"}; fi
UPDATES=${UPDATES:-1200}
python -c "import torch; print('torch', torch.__version__, '| device', '$DEVICE',
      torch.cuda.get_device_name() if '$DEVICE'.startswith('cuda') else '')"
# shellcheck disable=SC2086
python benchmarks/throughput.py --seeds $KS --updates "$UPDATES" --device "$DEVICE"
# The on-policy path (issue 32): PPO CartPole at PureJaxRL's config with collector=rollout, ms per
# iteration by section at K members (benchmarks/onpolicy_seeds.py --profile; 40 iterations, the last
# 30 timed). Not yet run on a GPU: the CPU dry run (DEVICE=cpu PPO_KS="1 4") checks the script only.
if [ "$DEVICE" = cpu ]; then PPO_KS=${PPO_KS:-"1 4"}; else PPO_KS=${PPO_KS:-"1 64 256 1024"}; fi
for k in $PPO_KS; do
  python benchmarks/onpolicy_seeds.py --profile "$k" --core 0 --also "device=$DEVICE"
done
