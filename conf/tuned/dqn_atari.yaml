# @package _global_
# Applied to `algo=dqn env=atari` (any game): CleanRL's dqn_atari.py defaults (the DQN paper's Nature
# CNN and a linear Q head, PyTorch's default init, 1 env, a 1M replay buffer, batch 32, Adam at lr 1e-4,
# gamma 0.99, the squared TD error, no double DQN, no gradient clipping). Units: a trainer frame is an
# agent step (4 Atari frames); CleanRL's steps are agent steps too. Its schedule, in this trainer's terms:
# - 80,000 random steps first (learning_starts), then one gradient step every 4 agent steps
#   (train_frequency): an iteration collects 4 steps and takes 1 gradient step;
# - the target network copied every 1,000 agent steps: every 250 gradient steps;
# - epsilon linear from 1 to 0.01 over the first 1M agent steps (10% of 10M); here it anneals per
#   gradient step after the random warm-up, so it starts at CleanRL's value there (0.92) and reaches
#   0.01 at the same 1M agent steps ((1M - 80k) / 4 = 230,000 gradient steps);
# - 10M agent steps (40M frames): 2,500,000 iterations, about 48 h on one core here (14.5 it/s); cut it with
#   trainer.iterations (the issue's curve: as far as fits) and resume it.
# The replay stores each frame once (rlpipe/frame_replay.py): ~7.1 GB for the 1M transitions.
env:
  num_envs: 1              # CleanRL's one env (env/atari.yaml's 8 copies are PPO's layout)
trainer:
  iterations: 2500000
  eval_every: 25000        # 100,000 agent steps; whole games
  eval_episodes: 8
  log_every: 1000
  checkpoint_every: 25000  # the frame replay goes to its own file, the newest only (docs/guide/resume.md)
  final_policy: last
  final_eval_episodes: 30  # the issue's protocol: 30 games

algo:  # the defaults already give the squared TD error, 4 frames + 1 update an iteration, eps_end 0.01
  lr: 1.0e-4
  lr_end_factor: 1.0
  double_dqn: false
  batch_size: 32
  buffer_size: 1000000
  init_random_frames: 80000
  target_update:
    period: 250
  exploration:
    eps_init: 0.92
    annealing_steps: 230000
  q_network:
    encoder: nature_cnn
    num_cells: []
    init: torch_default
