"""Config checks that run before any env, network or worker is built.

Each failure is one `ConfigError` line naming the key, its value and what is allowed.
"""

from __future__ import annotations

import importlib.util
import math

from omegaconf import DictConfig, OmegaConf

from rlpipe.errors import ConfigError
from rlpipe.schema import ALGO_SCHEMAS, Config, EnvConfig, TrainerConfig, unknown_key


def saved_config(path) -> DictConfig:
    """A run's saved config.yaml (to resume it, or to load its agent), with the algo and trainer keys
    added to the schema since it was written set to their defaults: each new key's default is what
    the code did before the key existed (e.g. algo.n_steps=1), so an older run loads as it trained."""
    cfg = OmegaConf.load(path)
    schema = ALGO_SCHEMAS.get(OmegaConf.select(cfg, "algo.name"))
    defaults = {"trainer": OmegaConf.to_container(OmegaConf.structured(TrainerConfig))}
    if schema is not None:
        defaults["algo"] = OmegaConf.to_container(OmegaConf.structured(schema))
    return OmegaConf.merge(defaults, cfg)


def _need(ok: bool, key: str, value, allowed: str) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r} is out of range: it must be {allowed}")


def check_device(name: str) -> None:
    import torch

    try:
        device = torch.device(name)
    except (RuntimeError, TypeError):
        raise ConfigError(f"device={name!r} is not a torch device: use cpu, cuda or cuda:<index>") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"device={name}: this machine has no CUDA device (torch.cuda.is_available() is False; "
                          f"torch {torch.__version__}); use device=cpu")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise ConfigError(f"device={name}: this machine has {torch.cuda.device_count()} CUDA device(s)")
    if device.type not in ("cpu", "cuda"):
        raise ConfigError(f"device={name}: only cpu and cuda are supported")


def compile_options(options: dict) -> dict:
    """`trainer.compile_options` as `torch.compile(options=...)` takes them: nested keys joined by dots
    (`+trainer.compile_options.cpp.simdlen=1` composes as {cpp: {simdlen: 1}}), each an inductor
    config key; an unknown one is refused here, before anything is built, not at the first update."""
    import torch
    import torch._inductor

    def flat(tree: dict, prefix: str = "") -> dict:
        out = {}
        for key, value in tree.items():
            out.update(flat(value, f"{prefix}{key}.") if isinstance(value, dict) else {f"{prefix}{key}": value})
        return out

    options = flat(options)
    known = set(torch._inductor.list_options())
    unknown = [k for k in options if k not in known]
    if unknown:
        raise ConfigError(f"trainer.compile_options.{unknown[0]} is not a torch.compile (inductor) option "
                          f"of torch {torch.__version__}")
    return options


def _non_finite(tree, prefix: str = ""):
    """The first key holding a NaN or infinite float, or None."""
    for key, value in (tree.items() if isinstance(tree, dict) else enumerate(tree)):
        if isinstance(value, dict | list):
            found = _non_finite(value, f"{prefix}{key}.")
            if found is not None:
                return found
        elif isinstance(value, float) and not math.isfinite(value):
            return f"{prefix}{key}", value
    return None


def check_config(cfg: DictConfig) -> None:
    tree = OmegaConf.to_container(cfg, resolve=True)
    # Config's own check recurses into trainer.*; algo and env are typed by their group's schema.
    for key, schema in (("", Config), ("env.", EnvConfig),
                        ("algo.", ALGO_SCHEMAS.get(tree.get("algo", {}).get("name")))):
        node = tree if not key else tree.get(key[:-1], {})
        typo = unknown_key(node, schema, key) if schema is not None else None
        if typo is not None:
            raise ConfigError(f"{typo} is not a setting of this config (a misspelled or unused key?)")
    bad = _non_finite(tree)
    if bad is not None:  # no setting here is meant to be NaN or infinite; caught before iteration 1
        raise ConfigError(f"{bad[0]}={bad[1]} is not a finite number")
    t, algo, env = cfg.trainer, cfg.algo, cfg.env
    for key in ("iterations", "eval_every", "eval_episodes", "final_eval_episodes", "log_every", "checkpoint_every"):
        _need(int(t[key]) >= 1, f"trainer.{key}", t[key], "an integer >= 1")
    if t.get("video_every") is not None:
        _need(int(t.video_every) >= 1, "trainer.video_every", t.video_every, "an integer >= 1 or null")
    _need(t.final_policy in ("best_eval", "last", "validated"), "trainer.final_policy", t.final_policy,
          "best_eval, last or validated")
    _need(cfg.get("init_from_parts", "all") in ("all", "policy"), "init_from_parts", cfg.get("init_from_parts"),
          "all or policy")
    for key in ("validation_candidates", "validation_episodes"):
        _need(int(t[key]) >= 1, f"trainer.{key}", t[key], "an integer >= 1")
    _need(int(env.num_envs) >= 1, "env.num_envs", env.num_envs, "an integer >= 1")
    _need(int(env.get("observation_stats_steps", 0)) >= 0, "env.observation_stats_steps",
          env.get("observation_stats_steps"), "an integer >= 0 (0: off)")
    _need(env.get("backend", "gymnasium") in ("torch", "gymnasium"), "env.backend", env.get("backend"),
          "torch or gymnasium")
    check_device(cfg.get("device", "cpu"))
    compile_options(OmegaConf.to_container(t.get("compile_options", {})))
    _need(int(cfg.get("num_seeds", 1)) >= 1, "num_seeds", cfg.get("num_seeds"), "an integer >= 1")
    if "ray_address" in cfg.collector and importlib.util.find_spec("ray") is None:
        raise ConfigError('collector=ray needs Ray, an optional extra: pip install -e ".[ray]"')
    if "num_workers" in cfg.collector:
        _need(int(cfg.collector.num_workers) >= 1, "collector.num_workers", cfg.collector.num_workers,
              "an integer >= 1")
        if "ray_address" not in cfg.collector:  # local worker processes: pipes and shared buffers each
            import resource

            files = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
            most = max(1, files // 32)  # an estimate (not measured): ~32 open files per TorchRL worker process
            _need(int(cfg.collector.num_workers) <= most, "collector.num_workers", cfg.collector.num_workers,
                  f"at most {most} here: this process may open {files} files and each worker process holds "
                  f"pipes and shared buffers (ulimit -n raises it)")
    _need(int(env.max_episode_steps) >= 1, "env.max_episode_steps", env.max_episode_steps, "an integer >= 1")
    if OmegaConf.select(env, "reward_shaping.form") is not None:
        _need(env.reward_shaping.form in ("bonus", "potential"), "env.reward_shaping.form", env.reward_shaping.form,
              "bonus or potential")

    for key in ("lr", "actor.lr", "critic.lr"):
        if OmegaConf.select(algo, key) is not None:
            _need(OmegaConf.select(algo, key) > 0, f"algo.{key}", OmegaConf.select(algo, key), "> 0")
    _need(0 < algo.gamma <= 1, "algo.gamma", algo.gamma, "in (0, 1]")
    if "frames_per_batch" in algo:
        _need(algo.frames_per_batch >= 1, "algo.frames_per_batch", algo.frames_per_batch, "an integer >= 1")
        _need(algo.frames_per_batch % env.num_envs == 0, "algo.frames_per_batch", algo.frames_per_batch,
              f"a multiple of env.num_envs={env.num_envs}")
    if "num_steps" in algo:
        _need(algo.num_steps >= 1, "algo.num_steps", algo.num_steps, "an integer >= 1")
    if "actor" in algo and "network" in algo.actor:
        _need(algo.actor.network in ("mlp", "lstm", "gru"), "algo.actor.network", algo.actor.network,
              "one of mlp, lstm, gru")
    for key in ("actor.l2", "critic.l2", "entropy_coef"):
        if OmegaConf.select(algo, key) is not None:
            _need(OmegaConf.select(algo, key) >= 0, f"algo.{key}", OmegaConf.select(algo, key), ">= 0")
    if "bootstrap" in algo:
        _need(algo.bootstrap in ("next_state", "last_state"), "algo.bootstrap", algo.bootstrap,
              "next_state or last_state")
    if "gae_lambda" in algo:
        _need(0 <= algo.gae_lambda <= 1, "algo.gae_lambda", algo.gae_lambda, "in [0, 1]")
    if "updates_per_batch" in algo:
        _need(algo.updates_per_batch >= 1, "algo.updates_per_batch", algo.updates_per_batch, "an integer >= 1")
    for key in ("num_epochs", "batch_size"):
        if key in algo:
            _need(algo[key] >= 1, f"algo.{key}", algo[key], "an integer >= 1")
    if "clip_epsilon" in algo:
        _need(0 < algo.clip_epsilon < 1, "algo.clip_epsilon", algo.clip_epsilon, "in (0, 1)")
        _need(0 <= algo.clip_end_factor <= 1, "algo.clip_end_factor", algo.clip_end_factor, "in [0, 1]")
    if algo.get("clip_value") is not None:
        _need(algo.clip_value > 0, "algo.clip_value", algo.clip_value, "> 0 or null")
    if "tau" in algo:
        _need(0 < algo.tau <= 1, "algo.tau", algo.tau, "in (0, 1]")
    if "alpha_init" in algo:
        _need(algo.alpha_init > 0, "algo.alpha_init", algo.alpha_init, "> 0")
        _need(algo.alpha_lr > 0, "algo.alpha_lr", algo.alpha_lr, "> 0")
        te = algo.target_entropy
        _need(te == "auto" or isinstance(te, int | float), "algo.target_entropy", te, "auto or a number")
    if algo.get("init") is not None:
        _need(algo.init in ("torch_default", "orthogonal"), "algo.init", algo.init, "torch_default or orthogonal")
    if OmegaConf.select(algo, "actor.scale") is not None:
        _need(algo.actor.scale in ("state", "parameter"), "algo.actor.scale", algo.actor.scale, "state or parameter")
    for key in ("actor.activation", "critic.activation"):
        if OmegaConf.select(algo, key) is not None:
            _need(OmegaConf.select(algo, key) in ("relu", "tanh"), f"algo.{key}", OmegaConf.select(algo, key),
                  "relu or tanh")
    if algo.get("max_grad_norm") is not None:
        _need(algo.max_grad_norm > 0, "algo.max_grad_norm", algo.max_grad_norm, "> 0 or null")
    if "lr_end_factor" in algo:
        _need(0 <= algo.lr_end_factor <= 1, "algo.lr_end_factor", algo.lr_end_factor, "in [0, 1]")
    if "buffer_size" in algo:
        _need(algo.buffer_size >= 1, "algo.buffer_size", algo.buffer_size, "an integer >= 1")
        _need(1 <= algo.batch_size <= algo.buffer_size, "algo.batch_size", algo.batch_size,
              f"between 1 and algo.buffer_size={algo.buffer_size}")
        _need(algo.init_random_frames >= 0, "algo.init_random_frames", algo.init_random_frames, ">= 0")
        _need(algo.get("n_steps", 1) >= 1, "algo.n_steps", algo.get("n_steps"), "an integer >= 1")
    if "buffer_size" in algo and "frames_per_batch" in algo and int(cfg.get("num_seeds", 1)) > 1:
        per_member = int(algo.frames_per_batch) * int(cfg.collector.get("num_workers", 1))
        _need(algo.buffer_size % per_member == 0, "algo.buffer_size", algo.buffer_size,
              f"a multiple of each member's frames per batch ({per_member}) with num_seeds > 1 "
              f"(rlpipe.members.MemberSampler)")
    if OmegaConf.select(algo, "q_network.noisy"):
        _need(algo.q_network.init == "torch_default", "algo.q_network.init", algo.q_network.init,
              "torch_default with algo.q_network.noisy=true (NoisyLinear initialises its own means and scales)")
        _need(algo.q_network.noisy_std > 0, "algo.q_network.noisy_std", algo.q_network.noisy_std, "> 0")
    if OmegaConf.select(algo, "distributional.enabled"):
        d = algo.distributional
        _need(d.atoms >= 2, "algo.distributional.atoms", d.atoms, "an integer >= 2")
        _need(d.v_min < d.v_max, "algo.distributional.v_min", d.v_min, f"< algo.distributional.v_max={d.v_max}")
        _need(algo.double_dqn, "algo.double_dqn", algo.double_dqn,
              "true with algo.distributional.enabled=true (TorchRL's DistributionalDQNLoss takes the next "
              "action from the online network)")
    if "exploration" in algo:
        x = algo.exploration
        for key in ("eps_init", "eps_end", "base_epsilon"):
            _need(0 <= x[key] <= 1, f"algo.exploration.{key}", x[key], "in [0, 1]")
        _need(x.eps_end <= x.eps_init, "algo.exploration.eps_end", x.eps_end,
              f"<= algo.exploration.eps_init={x.eps_init}")
        _need(x.annealing_steps >= 1, "algo.exploration.annealing_steps", x.annealing_steps, "an integer >= 1")
    if "target_update" in algo:
        if algo.target_update.tau is None:
            _need(algo.target_update.period >= 1, "algo.target_update.period", algo.target_update.period, ">= 1")
        else:
            _need(0 < algo.target_update.tau <= 1, "algo.target_update.tau", algo.target_update.tau, "in (0, 1]")
