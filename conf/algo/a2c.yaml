# A2C (rlpipe/algos/a2c.py): on-policy, one update per collected batch of env.num_envs x num_steps frames.
defaults:
  - a2c_schema
  - _self_

name: a2c
builder: rlpipe.algos.a2c.make_agent
num_steps: 32           # steps per env copy per update (the report's num_steps)
updates_per_batch: 1
gamma: 0.99
gae_lambda: 1.0         # 1.0: discounted returns bootstrapped at the segment end, advantage = G - V(s)
bootstrap: next_state  # value of the state after the segment; last_state: the report code's V(s_{T-1})
entropy_coef: 0.01
critic_coef: 0.5        # critic MSE weighted 0.5
loss_critic_type: l2
lr_end_factor: 1.0
max_grad_norm: null
actor:
  network: mlp          # mlp | lstm | gru: a recurrent cell replaces the first hidden layer
  num_cells: [128, 64, 32]
  distribution: auto    # normal (tanh mean, softplus scale) for continuous actions, categorical for discrete
  min_scale: 1.0e-4
  scale: state          # state: a softplus head (the report's); parameter: state-independent, exp of a learned log (SB3's)
  lr: 5.0e-5
  l2: 0.0               # Keras-style l2 factor on the first layer's weights (the report's l2 is 0.01, never applied)
critic:
  num_cells: [128, 64]
  lr: 1.0e-2
  l2: 0.0
