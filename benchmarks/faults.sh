#!/usr/bin/env bash
# The reliability benchmark (benchmarks/faults.py): kill -9 at random points then resume (10 tries,
# row equality with an uninterrupted run), SIGTERM, a read-only output dir, a full disk (a 3 MB tmpfs),
# runs started at once, a corrupt latest checkpoint and a list of bad overrides. One line per fault and
# a final count; under 10 minutes on 2 cores. The filesystem checks mount a tmpfs (root) or are skipped.
#   bash benchmarks/faults.sh            KILL_TRIES=10 FAULTS_SEED=0 by default
set -euo pipefail
cd "$(dirname "$0")/.."
python benchmarks/faults.py
