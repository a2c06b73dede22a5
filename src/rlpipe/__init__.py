"""rlpipe: a Hydra-configured RL training pipeline on TorchRL (see README.md and the docs site in docs/)."""

from rlpipe.schema import register as _register_schemas

_register_schemas()

# The Python API (rlpipe/api.py), imported on first use: every entry point imports rlpipe, and the
# API's imports (torch, TorchRL, Gymnasium) would slow `import rlpipe` for them all.
_API = ("train", "load_agent", "evaluate", "TrainResult", "TrainedAgent")


def __getattr__(name: str):
    if name in _API:
        from rlpipe import api

        return getattr(api, name)
    raise AttributeError(f"module 'rlpipe' has no attribute {name!r}")


def quiet_third_party() -> None:
    """Silences the known, harmless messages of the stack on every run (called by the entry points):
    tensordict 0.14.3's FutureWarning that torch's `inline_inbuilt_nn_modules` is deprecated, its
    UserWarning that `lock_()` inside a compiled graph skips a weakref check (SACLoss, compiled), and
    TorchRL's INFO line for each replay storage it allocates. Nothing else is filtered."""
    import logging
    import warnings

    warnings.filterwarnings("ignore", message=r".*inline_inbuilt_nn_modules is deprecated.*", category=FutureWarning)
    warnings.filterwarnings("ignore", message=r"Using lock_\(\) inside a compiled graph.*", category=UserWarning)

    class _StorageInit(logging.Filter):
        def filter(self, record: logging.LogRecord) -> bool:
            return not record.getMessage().startswith("Initialized LazyTensorStorage")

    logging.getLogger("torchrl").addFilter(_StorageInit())
