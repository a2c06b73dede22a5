"""The gradient step: loss -> backward -> (per-member clipping) -> optimizer -> target networks,
the loss compiled (the timings behind what is compiled and how: docs/implementation.md,
"Compiling the update").

Each member minimises the sum of the loss module's `loss*` terms, each reduced to that member's mean.
The step returns every term per member as well, so that the metrics show the actor's, critic's,
temperature's and entropy's losses apart (`loss_actor`, `loss_qvalue`, ...), as CleanRL logs them.
With a policy delay (TD3) the steps between the actor's train the critic alone; they report the
actor's term as its last step left it.
"""

from __future__ import annotations

import torch

from rlpipe.agent import Agent
from rlpipe.members import clip_grad_norm_per_member, member_loss


def compile_step(fn, options: dict | None = None, module_guards: bool = True, backend: str = "inductor", **kwargs):
    """`torch.compile`; with `module_guards=False`, without Dynamo's guards on modules, where the
    trainer changes no module attribute between calls (parameters, buffers and schedules change in
    place, as graph inputs): those guards were the costliest part of each call's check, in the
    gradient step and in the compiled rollout's step alike. Not for every loss:
    DistributionalDQNLoss's graph breaks (`.item()`) then resumed on a stale frame
    (`tests/test_config.py::test_the_compiled_update_compiles_on_its_first_call_only[rainbow]`)."""
    if not module_guards:
        options = {**(options or {}), "guard_filter_fn": torch.compiler.skip_guard_on_all_nn_modules_unsafe}
    return torch.compile(fn, backend=backend, options=options or None, **kwargs)


def loss_terms(loss: torch.nn.Module) -> list[str]:
    """The `loss*` entries the loss module returns, in its order (the metrics' per-term columns).
    A loss with a single `loss` entry (DQN's) has no terms beside the total."""
    keys = getattr(loss, "out_keys", None) or ["loss"]
    return [k for k in keys if k.startswith("loss") and k != "loss"]


def make_update(agent: Agent, compile: bool, compile_options: dict | None = None, backend: str = "inductor"):
    """One gradient step on a batch; returns (each member's total loss [K], {term: [K]}); the total is
    the sum of the terms returned. `compile_options`: inductor options for the compiled loss
    (rlpipe.config.compile_options); `backend`: torch.compile's (`trainer.compile_backend`).

    `agent.policy_delay` > 1 (TD3): the last of every `policy_delay` steps trains `agent.loss` whole
    and steps the target networks, as SB3's TD3 does (`_n_updates % policy_delay == 0`); the others
    train `agent.critic_loss` only, so the actor has no gradient and Adam leaves it as it is. Those
    report the actor's term as its latest step left it (NaN before its first); `agent.gradient_steps`
    and these latest terms are checkpointed, so a resumed run keeps its place in the cycle."""
    named = list(agent.loss.named_parameters())
    params, dims = [p for _, p in named], [agent.member_dim(name) for name, _ in named]
    members = agent.members

    def losses_of(loss_module):
        def member_losses(batch):
            losses = loss_module(batch)
            terms = {k: member_loss(v, members) for k, v in losses.items() if k.startswith("loss")}
            return sum(terms.values()), terms
        return member_losses

    member_losses = losses_of(agent.loss)

    # Per-call Python overhead in the loss dominates at these network sizes, so the loss (its forward,
    # and through AOTAutograd its backward) is compiled. Only the loss: Dynamo will not trace
    # `Optimizer.zero_grad`, and compiling the whole step split it into three graphs, slower than the
    # compiled loss with the algorithms' fused Adam.
    if compile:
        settle_lazy_attributes(agent.loss)

    def compiled(fn):
        return compile_step(fn, compile_options, agent.module_guards, backend) if compile else fn

    forward = compiled(member_losses)
    terms_of_policy_steps = loss_terms(agent.loss)  # the columns every step reports
    critic_forward = compiled(losses_of(agent.critic_loss)) if agent.policy_delay > 1 else None

    def update(batch):
        agent.gradient_steps += 1
        policy_step = agent.gradient_steps % agent.policy_delay == 0
        loss, terms = (forward if policy_step else critic_forward)(batch)
        agent.optimizer.zero_grad(set_to_none=True)
        loss.sum().backward()  # members share no parameter: each gets exactly its own gradient
        if agent.max_grad_norm is not None:
            clip_grad_norm_per_member(params, agent.max_grad_norm, members, dims)
        agent.optimizer.step()
        if policy_step and agent.target_updater is not None:
            agent.target_updater.step()
        terms = {k: v.detach() for k, v in terms.items() if k != "loss"}
        if agent.policy_delay == 1:
            return loss.detach(), terms
        agent.loss_terms.update(terms)
        reported = {k: agent.loss_terms.get(k, torch.full_like(loss, torch.nan)) for k in terms_of_policy_steps}
        return sum(v for v in reported.values() if not v.isnan().all()), reported

    return update


def make_advantage(agent: Agent, compile: bool, compile_options: dict | None = None, backend: str = "inductor"):
    """The agent's per-batch advantage estimate (PPO's GAE), without gradients; compiled with the
    update, as a graph of its own: most of GAE's time eagerly is the critic on every observation and
    next observation, and that is what compiles; PPO's keeps TorchRL's GAE itself out of the graph
    (rlpipe/algos/ppo/agent.py; docs/implementation.md, "GAE outside the compiled graph")."""
    if agent.advantage is None:
        return None
    estimate = (compile_step(agent.advantage, compile_options, agent.module_guards, backend) if compile
                else agent.advantage)

    def advantage(batch):
        with torch.no_grad():
            return estimate(batch)

    return advantage


def settle_lazy_attributes(loss: torch.nn.Module) -> None:
    """TorchRL's losses and value estimators fill some attributes on their first call (DQNLoss's
    `in_keys`, GAE's `vmap_randomness`). Compiled, that first call is traced with them unset and
    the second call recompiles (DQN's loss; one more graph for A2C's GAE). Reading them once first,
    eagerly, leaves nothing for the first call to fill."""
    for module in loss.modules():
        for name in ("in_keys", "vmap_randomness"):
            if isinstance(getattr(type(module), name, None), property):
                try:
                    getattr(module, name)
                except AttributeError:  # DistributionalDQNLoss has the property but never sets in_keys
                    pass
