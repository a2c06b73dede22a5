# @package _global_
# Applied to `algo=sac env=pendulum`: RL Zoo's SAC Pendulum-v1 (hyperparams/sac.yml: 20k steps,
# learning_rate 1e-3 for actor, critics and temperature, SB3's other defaults). Zoo steps one env
# and takes one gradient step per frame; here 4 copies step together and 4 gradient steps follow:
# the same updates per frame, a quarter of the TorchRL calls.
trainer:
  iterations: 4975      # 100 random warm-up frames + 4975 x 4 copies = 20k frames per member (Zoo counts both)
  eval_every: 250
  log_every: 50
  checkpoint_every: 1000
  compile_options:      # inductor's vector code off: SAC's step ~30% cheaper on this AVX2 CPU (docs/benchmarks.md "Update cost")
    cpp:
      simdlen: 1

algo:
  alpha_lr: 1.0e-3
  actor:
    lr: 1.0e-3
  critic:
    lr: 1.0e-3
