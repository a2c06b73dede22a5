seed: 0
num_seeds: 1
device: cpu
resume: null
trainer:
  iterations: 5000
  eval_every: 250
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: best_eval
  log_every: 50
  checkpoint_every: 1000
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
  video_every: null
algo:
  name: sac
  builder: rlpipe.algos.sac.make_agent
  gamma: 0.99
  lr_end_factor: 1.0
  max_grad_norm: null
  frames_per_batch: 4
  updates_per_batch: 4
  batch_size: 256
  buffer_size: 1000000
  init_random_frames: 100
  tau: 0.005
  loss_function: l2
  learn_alpha: true
  alpha_init: 1.0
  alpha_lr: 0.001
  target_entropy: auto
  actor:
    num_cells:
    - 256
    - 256
    lr: 0.001
    min_scale: 0.0001
  critic:
    num_cells:
    - 256
    - 256
    lr: 0.001
env:
  name: Pendulum-v1
  backend: torch
  kwargs: {}
  max_episode_steps: 200
  num_envs: 4
  truncation_is_terminal: false
  normalize_observations: false
  reward_shaping: null
  plot_ylim:
  - -1700.0
  - 0.0
  success: -200
collector:
  _target_: rlpipe.collectors.make_collector
  num_workers: 1
  in_process:
    track_traj_ids: false
    return_same_td: true
    auto_register_policy_transforms: false
  workers:
    update_at_each_batch: true
    cat_results: stack
    num_threads: 1
    auto_register_policy_transforms: false
logger:
  backend: null
