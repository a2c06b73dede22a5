seed: 0
resume: null
trainer:
  iterations: 150000
  eval_every: 1000
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: best_eval
  log_every: 200
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
  video_every: null
algo:
  name: dqn
  builder: rlpipe.algos.dqn.make_agent
  updates_per_batch: 1
  gamma: 1.0
  lr_end_factor: 1.0
  max_grad_norm: null
  frames_per_batch: 4
  batch_size: 256
  buffer_size: 100000
  init_random_frames: 10000
  lr: 0.0005
  loss_function: l2
  double_dqn: false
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
  kwargs: {}
  max_episode_steps: 200
  num_envs: 4
  truncation_is_terminal: true
  normalize_observations: false
  reward_shaping:
    _target_: rlpipe.envs.MountainCarShaping
    position_coef: 0.1
    position_offset: 1.2
    velocity_coef: 0.1
  plot_ylim:
  - -250.0
  - 50.0
  success: terminated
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
