algo:
  name: a2c
  builder: rlpipe.algos.a2c.make_agent
  num_steps: 8
  updates_per_batch: 1
  gamma: 0.99
  gae_lambda: 0.9
  bootstrap: next_state
  entropy_coef: 0.001
  critic_coef: 0.5
  loss_critic_type: l2
  lr_end_factor: 0.0
  max_grad_norm: 0.5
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
    lr: 0.001
    l2: 0.0
env:
  name: LunarLander-v3
  kwargs:
    continuous: true
  max_episode_steps: 1000
  num_envs: 16
  truncation_is_terminal: false
  normalize_observations: false
  reward_shaping:
    _target_: torchrl.envs.RewardScaling
    loc: 0.0
    scale: 0.01
  plot_ylim:
  - -400
  - 320
  success: 200
collector:
  _target_: torchrl.collectors.Collector
  track_traj_ids: false
  return_same_td: true
  auto_register_policy_transforms: false
logger:
  backend: null
seed: 0
trainer:
  iterations: 39062
  eval_every: 1000
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: best_eval
  log_every: 500
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
