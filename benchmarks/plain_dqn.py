"""A minimal plain PyTorch + Gymnasium DQN loop: the throughput yardstick for the trainer.

Same maths as `algo=dqn env=mountaincar`: one MountainCar-v0 env, 4 env steps per iteration with an
epsilon-greedy 2-100-50-3 Q-network, a 100k FIFO numpy replay, one Adam step on a batch of 256,
a hard target update every 1000 gradient steps. No TorchRL, no TensorDict.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn


def plain_dqn_iterations_per_second(
    iterations: int, *, frames_per_iteration: int = 4, seed: int = 0, warmup: int = 1000,
    fused_adam: bool = False, compile_update: bool = False,
) -> float:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    env = gym.make("MountainCar-v0")
    obs, _ = env.reset(seed=seed)
    q = nn.Sequential(nn.Linear(2, 100), nn.ReLU(), nn.Linear(100, 50), nn.ReLU(), nn.Linear(50, 3))
    target = nn.Sequential(nn.Linear(2, 100), nn.ReLU(), nn.Linear(100, 50), nn.ReLU(), nn.Linear(50, 3))
    target.load_state_dict(q.state_dict())
    optimizer = torch.optim.Adam(q.parameters(), lr=5e-4, fused=fused_adam)
    capacity, batch, gamma = 100_000, 256, 0.99
    b_obs = np.zeros((capacity, 2), np.float32)
    b_next = np.zeros((capacity, 2), np.float32)
    b_act = np.zeros(capacity, np.int64)
    b_rew = np.zeros(capacity, np.float32)
    b_term = np.zeros(capacity, np.float32)
    size = pos = 0

    def update(o, a, r, n, d):
        with torch.no_grad():
            y = r + gamma * (1.0 - d) * target(n).max(1).values
        loss = ((q(o).gather(1, a[:, None]).squeeze(1) - y) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        return loss.detach()

    if compile_update:
        update = torch.compile(update)

    def iteration(step: int, eps: float) -> None:
        nonlocal obs, size, pos
        for _ in range(frames_per_iteration):
            if rng.random() < eps:
                action = int(rng.integers(3))
            else:
                with torch.no_grad():
                    action = int(q(torch.as_tensor(obs)).argmax())
            nxt, reward, terminated, truncated, _ = env.step(action)
            b_obs[pos], b_next[pos], b_act[pos], b_rew[pos], b_term[pos] = obs, nxt, action, reward, terminated
            pos = (pos + 1) % capacity
            size = min(size + 1, capacity)
            obs = nxt if not (terminated or truncated) else env.reset()[0]
        idx = rng.integers(size, size=batch)
        update(
            torch.from_numpy(b_obs[idx]), torch.from_numpy(b_act[idx]), torch.from_numpy(b_rew[idx]),
            torch.from_numpy(b_next[idx]), torch.from_numpy(b_term[idx]),
        )
        if step % 1000 == 0:
            target.load_state_dict(q.state_dict())

    for step in range(warmup):
        iteration(step, 1.0)
    start = time.perf_counter()
    for step in range(iterations):
        iteration(step, max(0.01, 1.0 - step / 25_000))
    return iterations / (time.perf_counter() - start)


if __name__ == "__main__":
    torch.set_num_threads(1)
    print("eager", plain_dqn_iterations_per_second(3000))
    print("eager fused", plain_dqn_iterations_per_second(3000, fused_adam=True))
