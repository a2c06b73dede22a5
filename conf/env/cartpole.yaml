# Gymnasium CartPole-v1, stepped in torch (env.backend=torch) or through TorchRL's GymEnv.
defaults:
  - env_schema
  - _self_

name: CartPole-v1
backend: torch                # rlpipe/torch_envs.py: Gymnasium's dynamics batched in torch, bitwise equal
                              # (tests/test_torch_envs.py) and cheaper per step; gymnasium for Gymnasium's own
max_episode_steps: 500
num_envs: 4
truncation_is_terminal: false
normalize_observations: false # CartPole's velocities are unbounded
reward_shaping: null
plot_ylim: [0, 550]
success: truncated       # evaluation success: balanced until the 500-step limit
