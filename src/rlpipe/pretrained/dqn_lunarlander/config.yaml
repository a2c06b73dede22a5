seed: 0
num_seeds: 1
device: cpu
resume: null
init_from: null
trainer:
  iterations: 124750
  eval_every: 2500
  eval_episodes: 10
  final_eval_episodes: 100
  final_policy: best_eval
  validation_candidates: 5
  validation_episodes: 50
  log_every: 500
  checkpoint_every: 10000
  keep_checkpoints: 3
  compile: true
  torch_threads: 1
  progress_bar: false
  video_every: null
algo:
  name: dqn
  builder: rlpipe.algos.dqn.make_agent
  gamma: 0.99
  lr_end_factor: 1.0
  max_grad_norm: 10.0
  frames_per_batch: 4
  updates_per_batch: 2
  batch_size: 128
  buffer_size: 50000
  init_random_frames: 1000
  loss_function: smooth_l1
  n_steps: 3
  lr: 0.00063
  double_dqn: true
  target_update:
    period: 250
    tau: null
  exploration:
    eps_init: 1.0
    eps_end: 0.05
    annealing_steps: 30000
    base_epsilon: 0.0
  q_network:
    num_cells:
    - 256
    - 256
    init: torch_default
    output_weight_range: 0.03
    output_bias: -0.2
    dueling: false
  prioritized_replay:
    enabled: false
    alpha: 0.6
    beta: 0.4
    eps: 1.0e-06
env:
  name: LunarLander-v3
  backend: gymnasium
  kwargs: {}
  max_episode_steps: 1000
  num_envs: 4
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
