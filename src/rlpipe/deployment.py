"""Exporting a trained policy for deployment (src/export.py; options: conf/export.yaml): an ONNX
file (`torch.onnx.export(dynamo=True)`), a `torch.export` program (`pt2`) or an AOTInductor
package of it (`aoti`), checked against the PyTorch policy on observations from real episodes,
the check written beside it (check.json).

The exported graph maps the env's observations, as its family gives them before any
normalisation (float32; Atari's stacked uint8 frames), to the env's actions as evaluation plays
them: the run's own normaliser modules (bounds, frozen statistics, frozen running statistics),
then the deterministic policy (argmax for discrete actions, C51's expectation included; the
squashed, scaled mean for continuous ones). The batch dimension is dynamic.
"""

from __future__ import annotations

import importlib.metadata
import json
from pathlib import Path

import torch
from omegaconf import DictConfig, open_dict
from tensordict import TensorDict
from torch import nn
from torchrl.envs import EnvBase, ExplorationType, ObservationNorm, set_exploration_type
from torchrl.modules.tensordict_module.actors import DistributionalQValueModule

from rlpipe.envs import bounds_normalization, env_keys, family_of, is_discrete, make_env
from rlpipe.errors import AgentLoadError
from rlpipe.observation_stats import policy_transforms
from rlpipe.run_outputs import versions, write_json
from rlpipe.saved_agents import SavedAgent, load_agent
from rlpipe.seeding import SEED_OFFSETS

FORMATS = {"onnx": "model.onnx", "pt2": "model.pt2", "aoti": "model_aoti.pt2"}
OPSET = 18
CHECK_OBSERVATIONS = 1000
TOLERANCE = 1e-5  # continuous actions: max abs difference; discrete: a top-two margin that counts as a tie


class Standardise(nn.Module):
    """(x - loc) / scale, clipped to +-clip where given: an `ObservationNorm`'s standard-normal map
    (ours per member: one member's row) as plain tensor ops. TorchRL's keeps `standard_normal` as a
    buffer it branches on, which torch.export cannot trace."""

    def __init__(self, norm: ObservationNorm):
        super().__init__()
        if not norm.standard_normal:
            raise AgentLoadError("an ObservationNorm that is not standard_normal: its export is not supported")
        clip = getattr(norm, "clip", None)
        self.register_buffer("loc", norm.loc.reshape(-1).clone())
        self.register_buffer("scale", norm.scale.reshape(-1).clone())
        self.register_buffer("clip", None if clip is None else clip.reshape(-1).clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = (x - self.loc.to(x)) / self.scale.to(x)
        if self.clip is not None:
            bound = self.clip.to(x)
            y = torch.maximum(torch.minimum(y, bound), -bound)
        return y


class TracedDistributionalQValue(DistributionalQValueModule):
    """C51's greedy action as TorchRL computes it (the argmax of the support's expectation), without
    its check that the inputs are log-probabilities: a branch on the data, which torch.export cannot
    trace. The inputs are the network's log-softmax, so the check holds by construction."""

    def _support_expected(self, log_softmax_values: torch.Tensor, support=None) -> torch.Tensor:
        support = (self.support if support is None else support).to(log_softmax_values.device)
        return (log_softmax_values.exp() * support.unsqueeze(-1)).sum(-2)


class DeployedPolicy(nn.Module):
    """Raw observation -> action: the evaluation env's normalisers, then the deterministic policy."""

    def __init__(self, normalisers: list[Standardise], policy: nn.Module, observation_key, action_key):
        super().__init__()
        self.normalisers = nn.ModuleList(normalisers)
        self.policy = policy
        self.observation_key, self.action_key = observation_key, action_key

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.act(observation)[self.action_key]

    def act(self, observation: torch.Tensor) -> TensorDict:
        """Everything the policy writes (the action, and the Q-values or logits behind it)."""
        x = observation
        for normaliser in self.normalisers:
            x = normaliser(x)
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            return self.policy(TensorDict({self.observation_key: x}, batch_size=x.shape[:1]))


class MemberPolicies(nn.Module):
    """Several members' policies as one graph (`member=all`): [members, batch, *obs] -> [members, batch, *action]."""

    def __init__(self, members: list[DeployedPolicy]):
        super().__init__()
        self.members = nn.ModuleList(members)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return torch.stack([policy(observation[k]) for k, policy in enumerate(self.members)])


def raw_env(cfg: DictConfig, seed: int | list[int]) -> EnvBase:
    """The run's evaluation env without its normalisers, one copy per seed: what the exported graph reads."""
    env_cfg = cfg.env.copy()
    with open_dict(env_cfg):
        env_cfg.normalize_observations = False
    return make_env(env_cfg, train=False, seed=seed, num_envs=1)


def deployed_policy(saved: SavedAgent) -> DeployedPolicy:
    """The run's normalisers, in the evaluation env's order, around its policy. A loaded agent's
    running statistics are frozen ones (`MemberObservationNorm`); anything else the env carries for
    the policy (a recurrent state's primer) is refused."""
    cfg, agent = saved.cfg, saved.agent
    normalisers = []
    if cfg.env.get("normalize_observations", False):
        env = make_env(cfg.env, train=False, seed=cfg.seed, num_envs=1)
        normalisers.append(Standardise(bounds_normalization(env.base_env)))
        env.close()
    factory = policy_transforms(agent)
    for transform in factory() if factory is not None else []:
        if not isinstance(transform, ObservationNorm):
            raise AgentLoadError(f"algo={cfg.algo.name}: its policy needs {type(transform).__name__} in every env it "
                                 "acts in (a recurrent actor's state): its export is not supported")
        normalisers.append(Standardise(transform))
    for module in agent.policy.modules():
        if type(module) is DistributionalQValueModule:
            module.__class__ = TracedDistributionalQValue  # same state, same maths
    policy = DeployedPolicy(normalisers, agent.policy, agent.keys.observation, agent.keys.action)
    return policy.eval()


def episode_observations(policy: DeployedPolicy, env: EnvBase, count: int) -> torch.Tensor:
    """`count` observations from the policy's own episodes (reset as they end), [count, *obs_shape]."""
    keys = env_keys(env)
    shape, action_shape = env.observation_spec_unbatched[keys.observation].shape, env.action_spec.shape
    seen = []
    td = env.reset()
    with torch.no_grad():
        while len(seen) < count:
            observation = td[keys.observation].reshape(-1, *shape)  # one copy: batched as the graph reads it
            seen.append(observation.clone())
            td[keys.action] = policy(observation).reshape(action_shape)
            _, td = env.step_and_maybe_reset(td)
    return torch.cat(seen)[:count]


def _scores(out: TensorDict, policy: DeployedPolicy) -> torch.Tensor | None:
    """Per-action scores a discrete action is the argmax of: Q-values, C51's expected values, logits."""
    if "logits" in out.keys():
        return out["logits"]
    values = out["action_value"]
    if values.dim() == 3:  # C51: log-probabilities [batch, atoms, actions] over the actor's support
        support = next(m.support for m in policy.policy.modules() if hasattr(m, "support"))
        return (values.exp() * support.to(values)[:, None]).sum(-2)
    return values


def run_exported(path: Path, fmt: str, observations: torch.Tensor) -> torch.Tensor:
    if fmt == "onnx":
        session = onnxruntime().InferenceSession(str(path), providers=["CPUExecutionProvider"])
        return torch.from_numpy(session.run(None, {"observation": observations.numpy()})[0])
    if fmt == "aoti":
        return torch._inductor.aoti_load_package(str(path))(observations)
    return torch.export.load(str(path)).module()(observations)


def check(policies: list[DeployedPolicy], got: torch.Tensor, observations: torch.Tensor, discrete: bool) -> dict:
    """The exported graph's actions (`got`, [members, N, ...]) against each member's PyTorch policy
    on the same observations ([members, N, *obs])."""
    diffs, ties, differ = [], 0, torch.zeros(0, dtype=torch.bool)
    for policy, seen, actions in zip(policies, observations, got, strict=True):
        with torch.no_grad():
            out = policy.act(seen)
        want = out[policy.action_key]
        if not discrete:
            diffs.append((actions.to(want) - want).abs().max().item())
            continue
        top2 = _scores(out, policy).topk(2, -1).values
        tie = (top2[..., 0] - top2[..., 1]).abs() <= TOLERANCE * top2[..., 0].abs().clamp_min(1.0)
        member_differ = actions.reshape(want.shape) != want
        ties, differ = ties + int(tie.sum()), torch.cat([differ, member_differ & ~tie])
        diffs.append(int(member_differ.sum()))
    result = {"observations": observations.shape[1], "members": len(policies), "tolerance": TOLERANCE}
    if not discrete:
        return {**result, "max_abs_difference": max(diffs), "passed": max(diffs) <= TOLERANCE}
    return {**result, "near_ties": ties, "differing_actions": sum(diffs), "differing_outside_ties": int(differ.sum()),
            "passed": not bool(differ.any())}


def onnxruntime():
    try:
        import onnxruntime
    except ImportError:
        raise AgentLoadError("format=onnx needs onnx, onnxruntime and onnxscript: pip install -e '.[export]'") from None
    return onnxruntime


def spaces(env: EnvBase) -> dict[str, str]:
    """The observation and action spaces as the metadata states them (one copy's, batch first)."""
    keys = env_keys(env)
    obs, act = env.observation_spec_unbatched[keys.observation], env.full_action_spec_unbatched[keys.action]
    action = (f"discrete({int(act.space.n)}) int64" if is_discrete(act) else
              f"box{list(act.shape)} float32 low={act.space.low.tolist()} high={act.space.high.tolist()}")
    return {"observation_space": f"[batch, {', '.join(map(str, obs.shape))}] {str(obs.dtype).removeprefix('torch.')}",
            "action_space": f"[batch] {action}" if is_discrete(act) else f"[batch, {act.shape[-1]}] {action}"}


def write(policy: nn.Module, example: torch.Tensor, fmt: str, path: Path, metadata: dict[str, str]) -> None:
    """`example`: [batch, *obs], or [members, batch, *obs] for several members (the batch dim is dynamic)."""
    batch = {int(isinstance(policy, MemberPolicies)): torch.export.Dim("batch", min=1)}
    if fmt == "onnx":
        onnxruntime()
        import onnx

        torch.onnx.export(policy, (example,), str(path), input_names=["observation"], output_names=["action"],
                          dynamic_shapes={"observation": batch}, opset_version=OPSET, dynamo=True,
                          external_data=False, verbose=False)
        model = onnx.load(str(path))
        for node in model.graph.node:  # the exporter's per-node Python stack traces name this machine's paths
            kept = [p for p in node.metadata_props if p.key != "pkg.torch.onnx.stack_trace"]
            del node.metadata_props[:]
            node.metadata_props.extend(kept)
        for key, value in metadata.items():
            model.metadata_props.add(key=key, value=value)
        onnx.save(model, str(path))
        return
    program = torch.export.export(policy, (example,), dynamic_shapes={"observation": batch})
    if fmt == "aoti":  # AOTInductor: compiled to a shared library in the package, run without Python's graph
        torch._inductor.aoti_compile_and_package(program, package_path=str(path))
        write_json(path.with_name("metadata.json"), metadata)
        return
    torch.export.save(program, str(path), extra_files={"metadata.json": json.dumps(metadata)})


def sources(cfg: DictConfig) -> list[str | None]:
    """The run directories to load: the run, `member=<seed>`'s, or every member's (`member=all`);
    [None] for a shipped agent."""
    if cfg.run is None or cfg.get("member") is None:
        return [cfg.run]
    members = [p for p in Path(cfg.run).glob("seed_*") if (p / "metrics.csv").is_file()]
    seeds = sorted(int(p.name.removeprefix("seed_")) for p in members)
    if str(cfg.member) == "all":
        if not seeds:
            raise AgentLoadError(f"member=all: {cfg.run} trained one seed (no seed_<s>/ members); leave member out")
        return [str(Path(cfg.run) / f"seed_{s}") for s in seeds]
    if not str(cfg.member).lstrip("-").isdigit() or int(cfg.member) not in seeds:
        raise AgentLoadError(f"member={cfg.member} is not in {cfg.run} (its members: "
                             f"{', '.join(map(str, seeds)) or 'none'}; or member=all)")
    return [str(Path(cfg.run) / f"seed_{cfg.member}")]


def output_dir(cfg: DictConfig, run: str | None) -> Path:
    base = Path(run) if run is not None else Path("outputs/export") / cfg.pretrained
    out = Path(cfg.out) if cfg.out else base / "export" / cfg.format
    if out.is_dir() and any(out.iterdir()) and not cfg.overwrite:
        raise AgentLoadError(f"{out} exists and is not empty: pass overwrite=true or another out=")
    return out


def metadata_of(saved: SavedAgent, env: EnvBase, members: int) -> dict[str, str]:
    own = {"rlpipe": importlib.metadata.version("rlpipe"), **versions()}
    return {"env_id": saved.cfg.env.name, "env_kwargs": json.dumps(dict(saved.cfg.env.get("kwargs") or {})),
            "max_episode_steps": str(saved.cfg.env.max_episode_steps), "algo": saved.cfg.algo.name,
            **spaces(env), **family_of(saved.cfg.env).deployment_metadata(saved.cfg.env), "opset": str(OPSET),
            **({"members": str(members)} if members > 1 else {}),
            **{f"version_{k}": own[k] for k in ("rlpipe", "torch", "torchrl")}}


def export(cfg: DictConfig) -> dict:
    """`cfg` (conf/export.yaml's keys) -> the check's report, written as check.json beside the file."""
    if cfg.format not in FORMATS:
        raise AgentLoadError(f"format={cfg.format!r}: use {', '.join(FORMATS)}")
    runs = sources(cfg)
    saved = [load_agent(run, cfg.pretrained, cfg.checkpoint) for run in runs]
    out = output_dir(cfg, cfg.run if str(cfg.get("member")) == "all" else runs[0])
    policies = [deployed_policy(s) for s in saved]
    observations = []
    for k, (s, policy) in enumerate(zip(saved, policies, strict=True)):  # each member's own episodes
        env = raw_env(s.cfg, s.cfg.seed + SEED_OFFSETS["test"] + k * CHECK_OBSERVATIONS)
        observations.append(episode_observations(policy, env, CHECK_OBSERVATIONS))
    discrete = is_discrete(env.full_action_spec_unbatched[env.action_key])
    metadata = metadata_of(saved[0], env, len(saved))
    env.close()
    graph, stacked = (policies[0], False) if str(cfg.get("member")) != "all" else (MemberPolicies(policies), True)
    observations = torch.stack(observations)
    out.mkdir(parents=True, exist_ok=True)
    path = out / FORMATS[cfg.format]
    example = (observations[:, :2] if stacked else observations[0, :2]).clone()  # contiguous: no stride guards
    write(graph, example, cfg.format, path, metadata)
    got = run_exported(path, cfg.format, observations if stacked else observations[0])
    report = {"file": str(path), "format": cfg.format, **check(policies, got if stacked else got[None], observations,
                                                                discrete), "metadata": metadata}
    write_json(out / "check.json", {**report, "file": path.name})  # beside the file: named relative to itself
    if not report["passed"]:
        raise AgentLoadError(f"the exported {cfg.format} graph does not match the PyTorch policy: {out / 'check.json'}")
    return report
