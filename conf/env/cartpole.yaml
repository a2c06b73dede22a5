# Gymnasium CartPole-v1 through TorchRL's GymEnv.
name: CartPole-v1
max_episode_steps: 500
num_envs: 4
truncation_is_terminal: false
reward_shaping: null
plot_ylim: [0, 550]
