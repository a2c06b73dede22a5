"""Package a trained agent as a Hugging Face model folder: `python src/package.py run=outputs/<run>`
or `pretrained=<name>`; `push=<user>/<repo>` also uploads it.

Writes README.md (a model card: the evaluation as model-index metadata, the training command, how
to load it, the config), model.safetensors, config.yaml, eval.json (src/evaluate.py's report) and a
replay GIF (rlpipe/sharing.py). Options: conf/package.yaml.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from rlpipe import quiet_third_party
from rlpipe.errors import AgentLoadError, ConfigError
from rlpipe.sharing import package

quiet_third_party()


@hydra.main(version_base="1.3", config_path="../conf", config_name="package")
def main(cfg: DictConfig) -> None:
    try:
        done = package(cfg)
    except (AgentLoadError, ConfigError) as err:
        print(f"package: {err}", file=sys.stderr)
        sys.exit(2)
    except OSError as err:  # a failed upload, a full disk
        print(f"package: {err}", file=sys.stderr)
        sys.exit(1)
    r = done["report"]
    print(f"{r['algo']} on {r['env']}: mean_reward {r['mean']:.2f} +/- {r['std']:.2f} over {r['episodes']} episodes "
          f"(seeds {r['seed']}..{r['seed'] + r['episodes'] - 1})")
    print(f"model folder: {done['out']} ({', '.join(done['files'])})")
    if done["url"]:
        print(f"uploaded: {done['url']}")


if __name__ == "__main__":
    main()
