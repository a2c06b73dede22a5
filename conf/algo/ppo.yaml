# PPO (rlpipe/algos/ppo.py): on-policy; each iteration collects env.num_envs x num_steps frames, then
# trains num_epochs passes of shuffled minibatches of batch_size frames (per member) over them.
# Generic defaults are SB3's PPO (stable-baselines3 ppo.py); conf/tuned/ppo_<env>.yaml set RL Zoo's.
defaults:
  - ppo_schema
  - _self_

name: ppo
builder: rlpipe.algos.ppo.make_agent
num_steps: 2048          # steps per env copy per batch (SB3 n_steps)
num_epochs: 10
batch_size: 64           # minibatch frames per member; must divide num_steps x env.num_envs
gamma: 0.99
gae_lambda: 0.95
clip_epsilon: 0.2
clip_end_factor: 1.0     # clip_epsilon anneals linearly to clip_epsilon * clip_end_factor (1.0: constant)
clip_value: null         # clip the value update to +-clip_value around the collected values; null: none
normalize_advantage: true # per member and minibatch
entropy_coef: 0.0
critic_coef: 0.5
loss_critic_type: l2
lr_end_factor: 1.0       # both learning rates anneal linearly to lr * lr_end_factor (1.0: constant)
max_grad_norm: 0.5       # per member
init: torch_default      # orthogonal: SB3's init (gain sqrt 2 hidden, 0.01 policy heads, 1 value head, zero biases)
actor:
  network: mlp
  num_cells: [64, 64]
  activation: tanh
  distribution: auto     # normal (tanh mean, softplus scale: rlpipe/policies.py) or categorical
  min_scale: 1.0e-4
  scale: state          # state: a softplus head (the report's); parameter: state-independent, exp of a learned log (SB3's)
  lr: 3.0e-4
  l2: 0.0
critic:
  num_cells: [64, 64]
  activation: tanh
  lr: 3.0e-4
  l2: 0.0
