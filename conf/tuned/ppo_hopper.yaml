# @package _global_
# Applied to `algo=ppo env=hopper`: RL Zoo's PPO Hopper (hyperparams/ppo.yml Hopper-v3: `normalize: true`,
# one env x 512 steps, minibatch 32, 5 epochs, gamma 0.999, gae_lambda 0.99, lr 9.80828e-5, entropy
# 0.00229519, value coefficient 0.835671, max_grad_norm 0.7, ReLU 256-256 networks for pi and vf,
# log_std_init -2, ortho_init false; 1M steps). `normalize: true` is SB3's VecNormalize with Zoo's
# gamma: observations and rewards by running statistics, per member here (env.running_norm). What
# differs from SB3: the Gaussian mean is a tanh onto the action bounds (rlpipe/policies.py), where
# SB3's is unbounded and its actions are clipped.
env:
  num_envs: 1
  running_norm:
    observation: true
    reward: true

trainer:
  iterations: 1953      # 1953 x 512 = 999,936 frames per member
  eval_every: 40        # every 20,480 frames
  log_every: 10
  checkpoint_every: 200

algo:
  num_steps: 512
  batch_size: 32
  num_epochs: 5
  gamma: 0.999
  gae_lambda: 0.99
  entropy_coef: 0.00229519
  critic_coef: 0.835671
  max_grad_norm: 0.7
  actor:
    num_cells: [256, 256]
    activation: relu
    lr: 9.80828e-5
    scale: parameter
    log_scale_init: -2.0
  critic:
    num_cells: [256, 256]
    activation: relu
    lr: 9.80828e-5
