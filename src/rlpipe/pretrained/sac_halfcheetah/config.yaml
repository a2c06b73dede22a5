seed: 0
num_seeds: 1
device: cpu
resume: null
init_from: null
init_from_parts: all
trainer:
  iterations: 90000
  eval_every: 5000
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: validated
  validation_candidates: 5
  validation_episodes: 50
  log_every: 1000
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true
  compile_options:
    cpp:
      simdlen: 1
  torch_threads: 1
  progress_bar: true
  video_every: null
algo:
  name: sac
  gamma: 0.99
  lr_end_factor: 1.0
  max_grad_norm: null
  frames_per_batch: 1
  updates_per_batch: 1
  batch_size: 256
  buffer_size: 1000000
  init_random_frames: 10000
  loss_function: l2
  n_steps: 1
  tau: 0.005
  learn_alpha: true
  alpha_init: 1.0
  alpha_lr: 0.0003
  target_entropy: auto
  actor:
    num_cells:
    - 256
    - 256
    lr: 0.0003
    min_scale: 0.0001
  critic:
    num_cells:
    - 256
    - 256
    lr: 0.0003
  ou_noise:
    enabled: false
    sigma: 0.5
    theta: 0.15
    dt: 0.01
env:
  name: HalfCheetah-v5
  backend: gymnasium
  kwargs: {}
  max_episode_steps: 1000
  num_envs: 1
  truncation_is_terminal: false
  normalize_observations: false
  observation_stats_steps: 0
  reward_shaping: null
  plot_ylim:
  - -1000.0
  - 12000.0
  success: null
collector:
  _target_: rlpipe.collectors.make_collector
  num_workers: 1
  in_process:
    device: cpu
    track_traj_ids: false
    return_same_td: true
    auto_register_policy_transforms: false
  workers:
    update_at_each_batch: true
    cat_results: stack
    num_threads: 1
    auto_register_policy_transforms: false
logger:
  name: csv
  backend: null
  requires: null
  max_member_runs: 16
search: null
