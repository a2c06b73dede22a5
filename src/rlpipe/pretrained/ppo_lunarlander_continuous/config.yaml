seed: 0
num_seeds: 1
device: cpu
resume: null
trainer:
  iterations: 61
  eval_every: 3
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: best_eval
  log_every: 1
  checkpoint_every: 10
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
  video_every: null
algo:
  name: ppo
  builder: rlpipe.algos.ppo.make_agent
  gamma: 0.999
  lr_end_factor: 1.0
  max_grad_norm: 0.5
  num_steps: 1024
  num_epochs: 4
  batch_size: 64
  gae_lambda: 0.98
  clip_epsilon: 0.2
  clip_end_factor: 1.0
  clip_value: null
  normalize_advantage: true
  entropy_coef: 0.01
  critic_coef: 0.5
  loss_critic_type: l2
  init: orthogonal
  actor:
    network: mlp
    num_cells:
    - 64
    - 64
    distribution: auto
    min_scale: 0.0001
    lr: 0.0003
    l2: 0.0
    activation: tanh
    scale: parameter
  critic:
    num_cells:
    - 64
    - 64
    lr: 0.0003
    l2: 0.0
    activation: tanh
env:
  name: LunarLander-v3
  backend: gymnasium
  kwargs:
    continuous: true
  max_episode_steps: 1000
  num_envs: 16
  truncation_is_terminal: false
  normalize_observations: false
  reward_shaping: null
  plot_ylim:
  - -400.0
  - 320.0
  success: 200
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
search: null
