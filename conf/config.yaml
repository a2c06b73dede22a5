# Entry config of src/train.py. Groups mirror src/rlpipe: algo/ -> rlpipe/algos/<name>.py,
# env/ -> rlpipe/envs.py, collector/ -> a TorchRL collector, logger/ -> rlpipe/run_outputs.py.
defaults:
  - config_schema      # rlpipe/schema.py: types of every key
  - algo: dqn
  - env: mountaincar
  - collector: sync
  - logger: csv
  - _self_
  - optional tuned: ${algo}_${env}  # settings for one algo/env pair, where measured better (conf/tuned/)
  - experiment: null   # named, exact recipes (e.g. mountaincar_dqn_tutorial); they override tuned/

seed: 0
num_seeds: 1           # K independent agents in one process, seeds seed .. seed+K-1 (outputs in seed_<s>/)
device: cpu            # networks, loss, replay storage, torch-native envs (Gymnasium envs stay on the CPU)
resume: null           # a run directory: continue it from its latest checkpoint (with its own config)
init_from: null        # a fresh run that starts from a trained one's weights: a shipped agent's name (pretrained/)
                       # or a (member) run directory's best_policy.pt; e.g. another env variant's agent
init_from_parts: all   # all: every network it trained (critics, Q-networks too) | policy: its policy alone

trainer:               # rlpipe/trainer.py
  iterations: 150000   # each: one collector batch (algo.frames_per_batch) + algo.updates_per_batch updates
  eval_every: 1000     # iterations between greedy evaluations
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: validated  # which weights the final return reports: validated (the best of the validation_candidates
                           # best-evaluated weights and the last ones, re-evaluated on validation_episodes episodes
                           # of their own), best_eval (the best periodic evaluation) or last; summary.json holds each
  validation_candidates: 5
  validation_episodes: 50
  log_every: 200
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true        # torch.compile the update step (~25 s once; about 2x faster updates here)
  compile_options: {}  # its inductor options, nested: {cpp: {simdlen: 1}}, or +trainer.compile_options.cpp.simdlen=1
  torch_threads: 1     # small networks: one thread per run is fastest and lets runs share cores
  progress_bar: true
  video_every: null    # iterations between filmed evaluation episodes (<run>/videos/); null: none

hydra:
  callbacks:
    output_dir_check:   # an unwritable output directory is one line, not a traceback
      _target_: rlpipe.hydra_callbacks.OutputDirCheck
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}  # microseconds: runs started in the same second get their own
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
    subdir: ${hydra.job.num}
  job:
    chdir: false
