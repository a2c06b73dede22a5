"""rlpipe: a Hydra-configured RL training pipeline on TorchRL (see README.md and the docs site in docs/)."""

from rlpipe.schema import register as _register_schemas
from rlpipe.third_party import quiet_third_party  # noqa: F401  (the entry points call rlpipe.quiet_third_party)

_register_schemas()

# The Python API (rlpipe/api.py), imported on first use: every entry point imports rlpipe, and the
# API's imports (torch, TorchRL, Gymnasium) would slow `import rlpipe` for them all.
_API = ("train", "load_agent", "evaluate", "export", "TrainResult", "TrainedAgent")


def __getattr__(name: str):
    if name in _API:
        from rlpipe import api

        return getattr(api, name)
    raise AttributeError(f"module 'rlpipe' has no attribute {name!r}")
