# SAC (rlpipe/algos/sac.py): off-policy, continuous actions; each iteration collects frames_per_batch
# frames (a multiple of env.num_envs) and takes updates_per_batch gradient steps on replay draws.
# Generic defaults are SB3's SAC (stable-baselines3 sac.py); conf/tuned/sac_<env>.yaml set RL Zoo's.
defaults:
  - sac_schema
  - _self_

name: sac
builder: rlpipe.algos.sac.make_agent
frames_per_batch: ${env.num_envs}  # one step of every env copy; a multiple of env.num_envs
updates_per_batch: ${.frames_per_batch}  # one gradient step per frame (SB3: train_freq 1, gradient_steps 1)
batch_size: 256
buffer_size: 1000000     # per member
init_random_frames: 100  # uniform random actions first (SB3 learning_starts)
gamma: 0.99
n_steps: 1               # n-step returns (1: one-step TD targets)
tau: 0.005               # soft target update per gradient step
loss_function: l2
learn_alpha: true        # the entropy temperature is learned towards target_entropy
alpha_init: 1.0
alpha_lr: 3.0e-4
target_entropy: auto     # -(action dims)
lr_end_factor: 1.0
max_grad_norm: null
actor:
  num_cells: [256, 256]
  lr: 3.0e-4
  min_scale: 1.0e-4      # the scale's floor (softplus biased to 1 at 0, as TorchRL's sota SAC)
critic:
  num_cells: [256, 256]  # each of the two Q-networks
  lr: 3.0e-4
ou_noise:                # Ornstein-Uhlenbeck noise on the collected actions (TorchRL's module; off: the actor's own)
  enabled: false         # noise += theta (0 - noise) dt + sigma sqrt(dt) N(0, 1) per step, reset at episode starts
  sigma: 0.5
  theta: 0.15
  dt: 0.01
