"""Export a trained policy for deployment: `python src/export.py pretrained=<name> format=onnx` or
`run=<run dir> [member=<seed>] format=pt2` (options: conf/export.yaml; docs/guide/deploy.md).

Writes model.onnx (or model.pt2), mapping the env's raw observations to its actions as evaluation
plays them, and check.json: the exported graph against the PyTorch policy on 1,000 observations
from real episodes. A check that does not hold fails the export.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from rlpipe import quiet_third_party
from rlpipe.errors import AgentLoadError

quiet_third_party()


@hydra.main(version_base="1.3", config_path="../conf", config_name="export")
def main(cfg: DictConfig) -> None:
    from rlpipe.deployment import export

    try:
        r = export(cfg)
    except AgentLoadError as err:
        print(f"export: {err}", file=sys.stderr)
        sys.exit(2)
    if "max_abs_difference" in r:
        checked = f"max abs difference {r['max_abs_difference']:.2e}"
    else:
        checked = (f"{r['differing_actions']} differing actions ({r['differing_outside_ties']} outside "
                   f"{r['near_ties']} near-ties)")
    print(f"{r['file']}: {r['metadata']['algo']} on {r['metadata']['env_id']}, checked on {r['observations']} "
          f"observations from real episodes against the PyTorch policy: {checked}")


if __name__ == "__main__":
    main()
