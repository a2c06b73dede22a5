# @package _global_
# The A2C report (shared/seeds/a2c_lunarlander_continuous_report.txt) as its code runs. Where the
# code and the prose differ, this follows the code; the prose's value is in the comment. A2CConfig's
# defaults (rlpipe/schema.py) are the report's, so only what tuned/a2c_lunarlander_continuous.yaml
# changes is set back here; also the report's, as A2CConfig gives them: gamma 0.99, critic_coef 0.5
# (mse(estimated_return, state_v, sample_weight=0.5)), an l2 critic loss, and an mlp actor of
# [128, 64, 32] (the LSTM variant: algo.actor.network=lstm) and critic of [128, 64].
# Prose: kernel_regularizer "l2" on the first layer (Keras: 0.01). The training step never adds the
# layers' regularisation losses, so the code trains without it: actor.l2 and critic.l2 stay 0.0
# (algo.actor.l2=0.01 for the prose).
defaults:
  - override /algo: a2c
  - override /env: lunarlander_continuous

env:
  # The report runs one env per Ray worker and leaves the count unnamed; 12 parallel segments here.
  # One process steps the 12 copies: the same update as 12 worker processes (collector.num_workers=12
  # env.num_envs=1), which on this 2-core machine is slower.
  num_envs: 12
  reward_shaping: null  # raw rewards (tuned/ scales them for the tuned recipe)

trainer:
  iterations: 6000      # coordinator.train(num_updates=6000): 6000 x 12 x 32 = 2.3M frames
  eval_every: 200
  log_every: 200        # a row at each evaluation
  final_policy: last    # the report keeps its last weights

algo:
  num_steps: 32         # the report's num_steps
  gae_lambda: 1.0       # compute_discounted_cum_return: plain discounted returns, advantage = G - V(s)
  bootstrap: last_state # the code bootstraps with critic(states[-1]), the last state acted in, not the next one
  entropy_coef: 0.01    # ENTROPY_COEF is never given a value in the report: A2CLoss's default
  max_grad_norm: null   # apply_gradients on the raw mean gradients
  lr_end_factor: 1.0    # the report's learning rates are constant
  actor:
    lr: 5.0e-5          # the report's actor_lr
  critic:
    lr: 1.0e-2          # the report's critic_lr
