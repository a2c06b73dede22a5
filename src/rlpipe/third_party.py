"""The stack's known, harmless messages, silenced on every run by the entry points."""

from __future__ import annotations


def quiet_third_party() -> None:
    """Silences the known, harmless messages of the stack on every run (called by the entry points):
    tensordict 0.14.3's FutureWarning that torch's `inline_inbuilt_nn_modules` is deprecated, its
    UserWarning that `lock_()` inside a compiled graph skips a weakref check (SACLoss, compiled),
    TorchRL's INFO line for each replay storage it allocates, torch.onnx's warning per torchvision op
    it cannot register (no torchvision here) and torch.export's FutureWarning on pytree's `LeafSpec`
    (src/export.py). Nothing else is filtered."""
    import logging
    import warnings

    warnings.filterwarnings("ignore", message=r".*inline_inbuilt_nn_modules is deprecated.*", category=FutureWarning)
    warnings.filterwarnings("ignore", message=r"Using lock_\(\) inside a compiled graph.*", category=UserWarning)

    class _StorageInit(logging.Filter):
        def filter(self, record: logging.LogRecord) -> bool:
            return not record.getMessage().startswith("Initialized LazyTensorStorage")

    logging.getLogger("torchrl").addFilter(_StorageInit())

    class _NoTorchvision(logging.Filter):
        def filter(self, record: logging.LogRecord) -> bool:
            return not record.getMessage().startswith("torchvision is not installed")

    logging.getLogger("torch.onnx._internal.exporter._registration").addFilter(_NoTorchvision())
    warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)` is deprecated.*",
                            category=FutureWarning)
