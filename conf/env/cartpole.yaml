# Gymnasium CartPole-v1, stepped in torch (env.backend=torch) or through TorchRL's GymEnv.
# Observations stay raw (EnvConfig's default): CartPole's velocities are unbounded.
defaults:
  - env_schema
  - _self_

name: CartPole-v1
backend: torch                # rlpipe/torch_envs.py: Gymnasium's dynamics batched in torch, bitwise equal
                              # (tests/test_torch_envs.py) and cheaper per step; gymnasium for Gymnasium's own
max_episode_steps: 500
plot_ylim: [0, 550]
success: truncated       # evaluation success: balanced until the 500-step limit
