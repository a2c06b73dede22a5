"""A trained agent as a Hugging Face model folder (src/package.py; options: conf/package.yaml;
docs/guide/sharing.md): README.md (a model card whose metadata holds the evaluation), the policy's
weights as model.safetensors, the run's config.yaml, eval.json (src/evaluate.py's report) and a
replay video. `rlpipe.load_agent(run=<folder>)` and `src/evaluate.py run=<folder>` load it back.

The card is written through huggingface_hub (the `share` extra); nothing here touches the network
but `push=`.
"""

from __future__ import annotations

import importlib.util
import json
import re
import shlex
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf

from rlpipe.api import CONF_DIR, compose, one_line
from rlpipe.config import saved_config
from rlpipe.errors import AgentLoadError, ConfigError
from rlpipe.observation_stats import policy_transforms
from rlpipe.run_outputs import write_json
from rlpipe.saved_agents import MODEL_FILE, PRETRAINED_DIR, SavedAgent, is_member_dir, load_agent, write_model_file
from rlpipe.seeding import SEED_OFFSETS

CARD, EVAL = "README.md", "eval.json"
ONNX_FILE, ONNX_CHECK = "model.onnx", "onnx_check.json"  # src/export.py's file and check
COSMETIC = ("trainer.progress_bar",)  # keys that do not change what is trained (src/plot.py drops them too)
CHECKPOINT_OF = {"validated": "validated", "best_eval": "best", "last": "latest"}  # trainer.final_policy's file


def need_huggingface_hub() -> None:
    if importlib.util.find_spec("huggingface_hub") is None:
        raise ConfigError("model cards and push= need huggingface_hub, an optional extra: pip install 'rlpipe[share]'")


def package(cfg: DictConfig) -> dict:
    """`cfg` (conf/package.yaml's keys) -> {"out", "files", "report", "command", "url"}: the model
    folder written (and uploaded, with push=)."""
    from rlpipe.evaluate_run import evaluate

    need_huggingface_hub()
    if cfg.video not in ("gif", "mp4", "none"):
        raise ConfigError(f"video={cfg.video!r}: use gif, mp4 or none")
    for key in ("video_episodes", "frame_step", "downscale"):
        if int(cfg[key]) < 1:
            raise ConfigError(f"{key}={cfg[key]}: must be >= 1")
    checkpoint = source_checkpoint(cfg.run, cfg.checkpoint)
    saved = load_agent(cfg.run, cfg.pretrained, checkpoint)
    source_dir = Path(cfg.run) if cfg.run else PRETRAINED_DIR / cfg.pretrained
    out = Path(cfg.out) if cfg.out else source_dir / "hub" if cfg.run else Path("outputs/hub") / cfg.pretrained
    if holds_an_agent(out) or out.resolve() == source_dir.resolve():  # its config.yaml is never overwritten
        raise ConfigError(f"out={out} holds a run or a shipped agent: give the model folder a directory of its own")
    # src/evaluate.py's evaluation of the same agent, first: a bad option stops before a file is written.
    report = evaluate(OmegaConf.create({
        "run": cfg.run, "pretrained": cfg.pretrained, "checkpoint": checkpoint, "policy": "trained",
        "episodes": cfg.episodes, "seed": cfg.seed, "video": False, "video_episodes": 0, "out": str(out)}))
    Path(report.pop("path")).replace(out / EVAL)
    for old in out.glob("replay.*"):  # an earlier packaging's video, which this card would not describe
        old.unlink()
    write_model_file(out / MODEL_FILE, saved)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(saved.cfg, resolve=True))
    files = [CARD, MODEL_FILE, "config.yaml", EVAL]
    onnx = onnx_file(cfg, checkpoint, out) if cfg.get("onnx", True) else None
    if onnx is not None:
        files += [ONNX_FILE, ONNX_CHECK]
    if cfg.video != "none":
        from rlpipe.video import record_episodes

        video = record_episodes(saved.cfg.env, saved.agent.policy, out / "replay", episodes=cfg.video_episodes,
                                seed=report["seed"], policy_transforms=policy_transforms(saved.agent),
                                fps=max(1, round(30 / cfg.frame_step)), frame_step=cfg.frame_step,
                                downscale=cfg.downscale, gif=cfg.video == "gif")
        report["video"] = {**video, "path": Path(video["path"]).name, "seed": report["seed"]}
        write_json(out / EVAL, report)
        files.append(report["video"]["path"])
    command, notes = training_command(source_dir, saved.cfg)
    (out / CARD).write_text(model_card(saved, report, command, notes, cfg.pretrained, cfg.push, onnx))
    url = push(out, cfg.push, files) if cfg.push else None
    return {"out": out, "files": files, "report": report, "command": command, "url": url}


def onnx_file(cfg: DictConfig, checkpoint: str, out: Path) -> dict:
    """model.onnx, as src/export.py writes and checks it, and its check (onnx_check.json)."""
    import shutil
    import tempfile

    from rlpipe.deployment import export

    with tempfile.TemporaryDirectory() as tmp:
        check = export(OmegaConf.create({"run": cfg.run, "pretrained": cfg.pretrained, "member": None,
                                         "checkpoint": checkpoint, "format": "onnx", "out": tmp, "overwrite": True}))
        shutil.move(Path(tmp) / ONNX_FILE, out / ONNX_FILE)
    check["file"] = ONNX_FILE
    write_json(out / ONNX_CHECK, check)
    return check


def holds_an_agent(directory: Path) -> bool:
    """A run's or a shipped agent's directory (not a model folder, whose files package() rewrites)."""
    if any((directory / name).exists() for name in (".run", "checkpoints", "policy.pt", "best_policy.pt")):
        return True
    return (directory / "config.yaml").is_file() and not (directory / MODEL_FILE).is_file()


def source_checkpoint(run: str | None, checkpoint: str | None) -> str:
    """`checkpoint`, or where None the agent the run reports (`trainer.final_policy`): validated,
    best or latest. A run of several members is refused: each member is an agent of its own."""
    if run is None or not (Path(run) / "config.yaml").is_file():
        return checkpoint or "latest"  # a shipped agent's one file, or a directory load_agent refuses
    cfg = saved_config(Path(run) / "config.yaml")
    if cfg.get("num_seeds", 1) > 1 and not is_member_dir(Path(run)):
        raise AgentLoadError(f"{run} trained {cfg.num_seeds} members together: package one of them, "
                             f"run={Path(run) / f'seed_{cfg.seed}'} (seeds {cfg.seed}..{cfg.seed + cfg.num_seeds - 1})")
    return checkpoint or CHECKPOINT_OF.get(cfg.trainer.final_policy, "latest")


def training_command(source_dir: Path, cfg: DictConfig) -> tuple[str, list[str]]:
    """(the `python src/train.py ...` command that trains the agent's recipe, notes for the card).

    A CLI run recorded its overrides (.hydra/overrides.yaml; a member's are its run's): those. A run
    without them (the Python API's, a shipped agent) gets overrides derived from its config: the
    algo and env groups it was composed from, then each key whose value differs from what those
    compose to today. Either way the command is composed again and checked against the config."""
    member = is_member_dir(source_dir)
    run_dir = source_dir.parent if member else source_dir
    target = saved_config(run_dir / "config.yaml") if member else cfg
    recorded = run_dir / ".hydra" / "overrides.yaml"
    notes, unmatched = [], []
    if recorded.is_file():
        overrides = [o for o in yaml.safe_load(recorded.read_text()) or [] if not o.startswith("resume=")]
        notes.append("The run's own command line (its `.hydra/overrides.yaml`).")
    else:
        overrides, unmatched = derived_overrides(target)
        notes.append("The run did not record its command line (no `.hydra/overrides.yaml`): the command is derived "
                     "from its config.")
        if unmatched:
            notes.append("No override gives these parts of the config with today's `conf/` (an older build wrote "
                         "them): " + ", ".join(unmatched) + ".")
    composed = OmegaConf.to_container(compose_train(overrides), resolve=True)
    differ = [k for k, v in flat(OmegaConf.to_container(target, resolve=True)).items()
              if not k.startswith((*COSMETIC, *unmatched)) and lookup(composed, k) != v]
    which = "the run's config" if member else "the config below"
    if differ:
        notes.append(f"Composed with today's `conf/`, the command gives values other than {which}'s for: "
                     + ", ".join(differ) + ".")
    else:
        notes.append(f"Composed with today's `conf/`, it gives {which} on every key that config holds.")
    if member:
        notes.append(f"It trains {target.num_seeds} seeds together (`num_seeds`); this agent is member seed "
                     f"{cfg.seed} (`{source_dir.name}/`).")
    else:
        members = trained_members(source_dir)
        if members > 1:
            notes.append(f"This agent was trained as member seed {cfg.seed} of {members} seeds trained together "
                         f"(`num_seeds={members}`); the command trains that seed alone.")
    return "python src/train.py " + " ".join(shlex.quote(o) for o in overrides), notes


def trained_members(source_dir: Path) -> int:
    """How many members trained together with this agent (its summary's `run_members`; 1 without)."""
    for name in ("summary.json", "training_summary.json"):  # a run's, a shipped agent's
        if (source_dir / name).is_file():
            return int(json.loads((source_dir / name).read_text()).get("run_members", 1))
    return 1


def compose_train(overrides: list[str]) -> DictConfig:
    """conf/config.yaml with `overrides`, as src/train.py composes it (a bad one: a ConfigError line)."""
    from hydra import compose as hydra_compose
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    if not GlobalHydra.instance().is_initialized():
        return compose("config", overrides)
    try:  # inside src/package.py's Hydra app, whose config search path is conf/ too
        return hydra_compose("config", overrides=overrides)
    except (HydraException, OmegaConfBaseException) as err:
        raise ConfigError(one_line(err)) from None


def derived_overrides(cfg: DictConfig) -> tuple[list[str], list[str]]:
    """(overrides that compose to `cfg`, keys of `cfg` no override can give today). Only keys `cfg`
    holds are compared: a key added to conf/ since the run keeps today's default. A node whose
    `_target_` changed (e.g. a collector of an older build) is another object: left out, named."""
    tree = OmegaConf.to_container(cfg, resolve=True)
    groups = {p.stem: OmegaConf.load(p) for p in sorted((CONF_DIR / "env").glob("*.yaml"))}
    env = next((name for name, g in groups.items() if g.get("name") == tree["env"]["name"]
                and dict(g.get("kwargs") or {}) == (tree["env"].get("kwargs") or {})), None)
    overrides = [f"algo={tree['algo']['name']}", *([f"env={env}"] if env else [])]
    base = OmegaConf.to_container(compose_train(overrides), resolve=True)
    unmatched: list[str] = []

    def walk(saved: dict, today: dict, prefix: str) -> None:
        for key, value in saved.items():
            path = f"{prefix}{key}"
            if key not in today:
                unmatched.append(path)
            elif isinstance(value, dict) and isinstance(today[key], dict):
                if value.get("_target_") != today[key].get("_target_"):
                    unmatched.append(path)
                else:
                    walk(value, today[key], f"{path}.")
            elif value != today[key] and not path.startswith(COSMETIC):
                overrides.append(f"{path}={hydra_value(value)}")

    walk(tree, base, "")
    return overrides, unmatched


BARE = re.compile(r"[A-Za-z_][\w.\-/]*")


def hydra_value(value) -> str:
    """A value in Hydra's override grammar: null, true, 3, 0.0003, [256,256], {a:1}, 'a string'."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list):
        return "[" + ",".join(hydra_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{hydra_value(v)}" for k, v in value.items()) + "}"
    text = str(value)
    if BARE.fullmatch(text) and text.lower() not in ("null", "true", "false", "nan", "inf"):
        return text
    return "'" + text.replace("\\", "\\\\").replace("'", "\\'") + "'"


def flat(tree, prefix: str = "") -> dict:
    """A nested config as {dotted key: leaf}; lists and empty dicts are leaves."""
    if not isinstance(tree, dict) or not tree:
        return {prefix[:-1]: tree}
    out = {}
    for key, value in tree.items():
        out.update(flat(value, f"{prefix}{key}."))
    return out


MISSING = object()


def lookup(tree: dict, dotted: str):
    """The value at a dotted key of a nested dict, or MISSING."""
    for key in dotted.split("."):
        if not isinstance(tree, dict) or key not in tree:
            return MISSING
        tree = tree[key]
    return tree


def mean_reward(report: dict) -> str:
    """The model-index value, as the Hub's RL leaderboards read it: "mean +/- std"."""
    return f"{report['mean']:.2f} +/- {report['std']:.2f}"


def usage_section(pretrained: str | None, repo_id: str | None, onnx: bool = False) -> list[str]:
    """The card's "Usage": loading the folder (or the Hub repo) and playing an episode; with
    `onnx`, how onnxruntime alone plays model.onnx."""
    folder = f'snapshot_download("{repo_id}")' if repo_id else '"path/to/this/folder"'
    shipped = f'  # or, shipped with rlpipe: rlpipe.load_agent(pretrained="{pretrained}")' if pretrained else ""
    return ["## Usage", "", "```python", "import rlpipe",
            *(["from huggingface_hub import snapshot_download"] if repo_id else []), "",
            f"agent = rlpipe.load_agent(run={folder}){shipped}", "env = agent.make_env()", "obs, _ = env.reset(seed=0)",
            "agent.reset(); done = False", "while not done:",
            "    obs, reward, terminated, truncated, _ = env.step(agent.act(obs))",
            "    done = terminated or truncated", "```", "",
            *([f"Without torch: `{ONNX_FILE}` takes a batch of raw observations (`observation`, float32) and gives "
               "the actions (`action`) with onnxruntime alone, e.g. `onnxruntime.InferenceSession(\"model.onnx\")"
               ".run(None, {\"observation\": obs[None].astype(\"float32\")})[0][0]`; rlpipe's docs, "
               "\"Deploy\", play it in a Gymnasium loop.", ""] if onnx else [])]


def files_section(saved: SavedAgent, video: dict | None, onnx: dict | None) -> list[str]:
    """The card's "Files": one line each."""
    files = [f"- `{MODEL_FILE}`: the policy's weights"
             + (" and the observation statistics it normalises by" if saved.agent.observation_stats is not None
                else "") + " (safetensors: tensors only, nothing unpickled)",
             "- `config.yaml`: the run's resolved config, which rebuilds the env and the networks",
             f"- `{EVAL}`: the evaluation report (every episode's seed, return and length)"]
    if onnx:
        files += [f"- `{ONNX_FILE}`: the policy for onnxruntime, observation to action, with its normalisation "
                  "inside (src/export.py)", f"- `{ONNX_CHECK}`: that file against the PyTorch policy on "
                  f"{onnx['observations']} observations from real episodes"]
    if video:
        episodes = "one episode" if len(video["returns"]) == 1 else f"{len(video['returns'])} episodes"
        files.append(f"- `{video['path']}`: {episodes} filmed from seed {video['seed']} (Gymnasium's renderer), "
                     "return " + ", ".join(f"{r:.1f}" for r in video["returns"]))
    return files


def model_card(saved: SavedAgent, report: dict, command: str, notes: list[str], pretrained: str | None,
               repo_id: str | None, onnx: dict | None = None) -> str:
    """README.md: YAML metadata (library, tags, the evaluation as model-index) and the card's body."""
    from huggingface_hub import EvalResult, ModelCard, ModelCardData

    algo, env_id = saved.cfg.algo.name, saved.cfg.env.name
    made = ", ".join(f"{k}={v}" for k, v in (saved.cfg.env.get("kwargs") or {}).items())
    kwargs, video = (f" (`gymnasium.make` with `{made}`)" if made else ""), report.get("video")
    data = ModelCardData(
        library_name="rlpipe", tags=["reinforcement-learning", "deep-reinforcement-learning", "rlpipe", "torchrl",
                                     env_id, algo],
        model_name=algo.upper(),
        eval_results=[EvalResult(task_type="reinforcement-learning", task_name="reinforcement-learning",
                                 dataset_type=env_id, dataset_name=env_id, metric_type="mean_reward",
                                 metric_name="mean_reward", metric_value=mean_reward(report))])
    n, first = report["episodes"], report["seed"]
    seeds = f"seed {first}" if n == 1 else f"seeds {first}-{first + n - 1}"
    if first == saved.cfg.seed + SEED_OFFSETS["test"]:
        seeds += f" (its training seed + {SEED_OFFSETS['test']}: the episodes of its run's final test evaluation)"
    success = "" if report["success_rate"] is None else \
        f"; success rate {report['success_rate']:.0%} (`env.success: {report['success']}`)"
    origin = f"`pretrained={pretrained}`, shipped with rlpipe" if pretrained else f"the run's `{report['checkpoint']}`"
    iteration = "" if report["checkpoint_iteration"] is None else f" (iteration {report['checkpoint_iteration']})"
    again = "" if first == saved.cfg.seed + SEED_OFFSETS["test"] else f" seed={first}"
    body = [
        f"# {algo.upper()} agent for {env_id}",
        "",
        f"A policy trained by {algo.upper()} on Gymnasium's `{env_id}`{kwargs} with rlpipe (a Hydra-configured RL "
        f"pipeline on TorchRL). From {origin}{iteration}.",
        "",
        *([f"![{algo.upper()} on {env_id}]({video['path']})", ""] if video else []),
        "## Evaluation",
        "",
        f"mean_reward **{mean_reward(report)}** over {n} deterministic episodes, {seeds}; min {report['min']:.1f}, "
        f"max {report['max']:.1f}{success}. Measured with `src/evaluate.py`'s evaluation (torch "
        f"{report['versions']['torch']}, torchrl {report['versions']['torchrl']}).",
        "",
        "## Training",
        "",
        "```bash",
        command,
        "```",
        "",
        " ".join(notes),
        "",
        *usage_section(pretrained, repo_id, onnx is not None),
        f"`python src/evaluate.py run=<this folder> episodes={n}{again}` repeats the evaluation above.",
        "",
        "## Files",
        "",
        *files_section(saved, video, onnx),
        "",
        "## Config",
        "",
        "```yaml",
        OmegaConf.to_yaml(saved.cfg, resolve=True).rstrip(),
        "```",
        "",
    ]
    return str(ModelCard(f"---\n{data.to_yaml()}\n---\n\n" + "\n".join(body)))


def push(out: Path, repo_id: str, files: list[str]) -> str:
    """Uploads the folder's `files` to the Hub model repo `repo_id` (created if missing), not what else
    the folder holds (e.g. an evaluate.py report); returns the repo's URL."""
    from huggingface_hub import HfApi

    api = HfApi()
    try:
        url = api.create_repo(repo_id, repo_type="model", exist_ok=True)
        api.upload_folder(repo_id=repo_id, folder_path=out, allow_patterns=files,
                          commit_message="Upload an rlpipe agent (src/package.py)")
    except Exception as err:  # network, authentication, a bad repo id: huggingface_hub's own reason
        first = str(err).strip().splitlines()[0] if str(err).strip() else ""
        raise OSError(f"push={repo_id}: the upload failed ({type(err).__name__}: {first})") from None
    return str(url)
