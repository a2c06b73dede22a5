# DQN (rlpipe/algos/dqn.py): generic defaults. With env=mountaincar, conf/tuned/dqn_mountaincar.yaml
# pins the tutorial's training values instead (README "How the defaults differ from the tutorial").
defaults:
  - dqn_schema
  - _self_

name: dqn
builder: rlpipe.algos.dqn.make_agent
frames_per_batch: 4       # env steps collected per iteration (tutorial: collect_steps_per_iteration)
updates_per_batch: 1      # gradient steps per iteration
batch_size: 256
buffer_size: 100000       # FIFO: the oldest transition is overwritten first
init_random_frames: 10000 # uniform random policy before training starts
lr: 5.0e-4
lr_end_factor: 0.1        # learning rate decays linearly to lr * lr_end_factor over the run (1.0: constant)
gamma: 0.99
n_steps: 1                # n-step returns: reward over n steps, then gamma^n * the target Q (1: one-step TD)
loss_function: l2         # squared TD error (TF-Agents element_wise_squared_loss); smooth_l1 for Huber
double_dqn: true
max_grad_norm: null
target_update:
  period: 1000            # hard update: target <- online every `period` gradient steps
  tau: null               # set for a soft (Polyak) update every step instead
exploration:              # epsilon-greedy, annealed linearly per gradient step
  eps_init: 1.0
  eps_end: 0.01
  annealing_steps: 25000
  base_epsilon: 0.0       # floor: random with prob eps + (1 - eps) * base_epsilon
q_network:
  num_cells: [100, 50]
  init: tf_agents         # VarianceScaling(2.0) hidden, U(-0.03, 0.03) output, bias -0.2; or torch_default
  output_weight_range: 0.03
  output_bias: -0.2
  dueling: false          # value + advantage heads on the shared hidden layers: Q = V + A - mean(A)
  noisy: false            # noisy nets (Fortunato et al. 2018): every layer a TorchRL NoisyLinear, its noise
                          # redrawn after each gradient step; with init: torch_default (NoisyLinear's own)
  noisy_std: 0.5          # initial noise scale (sigma_0)
prioritized_replay:       # proportional prioritized replay (rlpipe/prioritized.py); off: uniform draws
  enabled: false
  alpha: 0.6              # P(i) ~ (|TD error| + eps)^alpha
  beta: 0.4               # importance weights (N P(i))^-beta, beta annealed linearly to 1 over the run
  eps: 1.0e-6
distributional:           # C51 (Bellemare et al. 2017): TorchRL's DistributionalDQNLoss over a return distribution
  enabled: false          # (its next action is the online network's: double DQN always; the loss is cross-entropy)
  atoms: 51
  v_min: -10.0            # the support's range: should cover the env's discounted returns
  v_max: 10.0
