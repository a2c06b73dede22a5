# Gymnasium MountainCar-v0, stepped in torch (env.backend=torch) or through TorchRL's GymEnv (rlpipe/envs.py).
defaults:
  - env_schema
  - _self_

name: MountainCar-v0
backend: torch                # rlpipe/torch_envs.py: Gymnasium's dynamics batched in torch, bitwise equal
                              # (tests/test_torch_envs.py) and cheaper per step; gymnasium for Gymnasium's own
max_episode_steps: 200        # gym's TimeLimit; evaluation episodes end here too
normalize_observations: true  # observation bounds mapped onto [-1, 1] (position and velocity alike)
reward_shaping:               # training env only; env.reward_shaping=null switches it off
  _target_: rlpipe.envs.MountainCarShaping
  position_coef: 0.1
  position_offset: 1.2
  velocity_coef: 0.1
  form: bonus                 # the tutorial's r + Phi(s'); potential: r + gamma * Phi(s') - Phi(s) (policy-invariant)
  gamma: ${algo.gamma}        # the potential form's discount: the algorithm's
plot_ylim: [-250, 50]
success: terminated      # evaluation success: the car reached the flag before the time limit
