"""Transfer: `init_from=` starts a fresh run from a trained agent's weights (a shipped agent or a
run's best_policy.pt), e.g. another env variant's agent. Only the weights transfer; the optimizer,
exploration and replay start fresh as the config says.
"""

from __future__ import annotations

import sys

from rlpipe.agent import Agent
from rlpipe.errors import AgentLoadError, ConfigError
from rlpipe.members import load_member_state_dict, member_state_dict
from rlpipe.saved_agents import initial_weights


def start_from(agent: Agent, source: str, algo: str, parts: str = "all") -> dict | None:
    """`init_from=`: every member starts from a trained agent's weights: with `parts=all` every network
    it was trained with (the policy and its critic or Q-networks; at the recipe's learning rates a fresh
    critic broke a member sooner, though the step size mattered more than the critic:
    docs/guide/transfer.md "Measured: LunarLanderContinuous with wind"), with `parts=policy` the policy
    alone. The rest (optimizer, exploration, replay) starts fresh as the config says, and target
    networks copy the loaded weights. A network of another shape is refused in one line.
    Returns the observation statistics the policy was trained with (None if it had none)."""

    try:
        state = initial_weights(source, algo)
    except AgentLoadError as err:
        raise ConfigError(f"init_from={source}: {err}") from None
    here = member_state_dict(agent.policy, 0)
    policy = state["policy"]
    if policy.keys() != here.keys():
        raise ConfigError(f"init_from={source}: its policy has other layers than this run's "
                          f"({sorted(policy.keys() ^ here.keys())[:3]} in one only)")
    for key, value in here.items():
        if policy[key].shape != value.shape:
            raise ConfigError(f"init_from={source}: its policy does not fit this run's network ({key} is "
                              f"{list(policy[key].shape)} there, {list(value.shape)} here)")
    networks = state["networks"] if parts == "all" else None
    if parts == "all" and networks is None:
        print(f"init_from={source}: its file holds the policy alone (saved before critics were): "
              "the other networks start fresh", file=sys.stderr)
    for k in range(agent.members):
        load_member_state_dict(agent.policy, k, policy)
        if networks is not None:
            try:
                agent.load_member_networks(k, networks)
            except ValueError as err:
                raise ConfigError(f"init_from={source}: its networks do not fit this run's: {err} "
                                  "(init_from_parts=policy loads its policy alone)") from None
    if agent.target_updater is not None:  # TorchRL initialised the targets from the random weights
        agent.target_updater.initialized = False
        agent.target_updater.init_()
    if state["observation_stats"] is None:
        return None
    return {key: value.expand(agent.members, -1) for key, value in state["observation_stats"].items()}
