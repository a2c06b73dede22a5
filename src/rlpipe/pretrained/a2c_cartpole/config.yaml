algo:
  name: a2c
  builder: rlpipe.algos.a2c.make_agent
  num_steps: 32
  updates_per_batch: 1
  gamma: 0.99
  gae_lambda: 1.0
  bootstrap: next_state
  entropy_coef: 0.01
  critic_coef: 0.5
  loss_critic_type: l2
  lr_end_factor: 1.0
  max_grad_norm: null
  actor:
    network: mlp
    num_cells:
    - 128
    - 64
    - 32
    distribution: auto
    min_scale: 0.0001
    lr: 0.001
    l2: 0.0
  critic:
    num_cells:
    - 128
    - 64
    lr: 0.005
    l2: 0.0
env:
  name: CartPole-v1
  max_episode_steps: 500
  num_envs: 4
  truncation_is_terminal: false
  normalize_observations: false
  reward_shaping: null
  plot_ylim:
  - 0
  - 550
  success: truncated
collector:
  _target_: torchrl.collectors.Collector
  track_traj_ids: false
  return_same_td: true
  auto_register_policy_transforms: false
logger:
  backend: null
seed: 0
trainer:
  iterations: 1000
  eval_every: 50
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: best_eval
  log_every: 50
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
