"""What TorchRL's `VecNorm` (VecNormV2, torchrl 0.14) keeps on a several-member env, against the
per-member running statistics of rlpipe/running_norm.py (SB3's RunningMeanStd), on the same steps:
Hopper-v5, 2 members x 2 copies, uniform random actions, `--steps` steps.

    python benchmarks/vecnorm_members.py --steps 2000

Prints VecNorm's statistics' shapes and count, its mean of the first observation (the torso's
height) per copy, and each member's own running mean and the raw mean of what the copies saw.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from torchrl.envs import VecNorm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
from rlpipe.envs import make_env  # noqa: E402
from rlpipe.running_norm import RunningNorm  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    warnings.filterwarnings("ignore")
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["algo=ppo", "env=hopper", "env.num_envs=2"])
    members, copies = 2, 2
    with_vecnorm, bare = (make_env(cfg.env, train=True, seed=[0, 1]) for _ in range(2))
    vecnorm = VecNorm(in_keys=["observation"], new_api=True)
    with_vecnorm.append_transform(vecnorm)
    ours = RunningNorm(members, 11, copies, observation=True, reward=False, gamma=0.99)
    seen = []
    a, b = with_vecnorm.reset(), bare.reset()
    torch.manual_seed(0)
    for _ in range(args.steps):
        action = bare.action_spec.rand()
        _, a = with_vecnorm.step_and_maybe_reset(a.set("action", action))
        out, b = bare.step_and_maybe_reset(b.set("action", action))
        obs = out["next", "observation"].double().reshape(members, copies, -1)
        ours.update_observations(obs)
        seen.append(obs)
    state = vecnorm.state_dict()["_extra_state"]
    loc = state["loc.-|-.observation"]
    raw = torch.cat(seen, 1)
    print(json.dumps({
        "steps": args.steps, "members": members, "copies_per_member": copies,
        "vecnorm_loc_shape": list(loc.shape), "vecnorm_count": int(state["count.-|-.observation"]),
        "vecnorm_height_mean_per_copy": [round(x, 4) for x in loc[:, 0].tolist()],
        "rlpipe_height_mean_per_member": [round(x, 4) for x in ours.obs_mean[:, 0].tolist()],
        "raw_height_mean_per_member": [round(x, 4) for x in raw[..., 0].mean(1).tolist()],
    }, indent=1))


if __name__ == "__main__":
    main()
