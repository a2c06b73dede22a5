# @package _global_
# PPO on CartPole-v1 with PureJaxRL's published config (purejaxrl/ppo.py, its CartPole run): the
# on-policy anchor of benchmarks/onpolicy_seeds.py. 4 envs x 128 steps, 4 epochs x 4 minibatches,
# lr 2.5e-4 annealed to 0, clip 0.2 with value clipping, entropy 0.01, tanh 64-64 networks with
# orthogonal init, 500k env steps per seed (976 updates). PureJaxRL's value loss is 0.5 x the
# squared error with coefficient 0.5; TorchRL's l2 has no 0.5, hence critic_coef 0.25. Its lr
# anneals once per batch of 16 minibatch steps; here it anneals every gradient step. Clip 0.2 and grad
# norm 0.5 are PPOConfig's defaults; lr_end_factor 0 comes from tuned/ppo_cartpole.yaml.
defaults:
  - override /algo: ppo
  - override /env: cartpole
  - override /collector: rollout   # the compiled step loop (rlpipe/rollout.py); collector=sync: TorchRL's

env:
  num_envs: 4           # PureJaxRL's NUM_ENVS

trainer:
  iterations: 976       # 976 x 4 x 128 = 499.7k frames per member
  eval_every: 61        # 16 evaluations
  log_every: 61         # a row at each evaluation
  checkpoint_every: 244 # 4 checkpoints a run

algo:
  num_steps: 128        # PureJaxRL's NUM_STEPS
  batch_size: 128       # 4 minibatches of the 512 frames
  num_epochs: 4         # UPDATE_EPOCHS
  gamma: 0.99           # GAMMA
  gae_lambda: 0.95      # GAE_LAMBDA
  clip_end_factor: 1.0   # not annealed (tuned/ppo_cartpole.yaml anneals it)
  clip_value: 0.2
  entropy_coef: 0.01
  critic_coef: 0.25
  init: orthogonal
  actor:
    lr: 2.5e-4          # LR, one optimizer for both
  critic:
    lr: 2.5e-4          # LR
