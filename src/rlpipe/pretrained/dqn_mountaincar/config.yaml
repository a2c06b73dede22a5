algo:
  name: dqn
  builder: rlpipe.algos.dqn.make_agent
  frames_per_batch: 4
  updates_per_batch: 1
  batch_size: 256
  buffer_size: 100000
  init_random_frames: 10000
  lr: 0.0005
  lr_end_factor: 1.0
  gamma: 1.0
  loss_function: l2
  double_dqn: false
  max_grad_norm: null
  target_update:
    period: 1000
    tau: null
  exploration:
    eps_init: 1.0
    eps_end: 0.01
    annealing_steps: 25000
    base_epsilon: 0.1
  q_network:
    num_cells:
    - 100
    - 50
    init: tf_agents
    output_weight_range: 0.03
    output_bias: -0.2
env:
  name: MountainCar-v0
  max_episode_steps: 200
  num_envs: 1
  truncation_is_terminal: true
  normalize_observations: false
  reward_shaping:
    _target_: rlpipe.envs.MountainCarShaping
    position_coef: 0.1
    position_offset: 1.2
    velocity_coef: 0.1
  plot_ylim:
  - -250
  - 50
  success: terminated
collector:
  _target_: torchrl.collectors.Collector
  track_traj_ids: false
  return_same_td: true
  auto_register_policy_transforms: false
logger:
  backend: null
seed: 0
trainer:
  iterations: 150000
  eval_every: 1000
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: last
  log_every: 200
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
