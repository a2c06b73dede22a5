"""rlpipe: a Hydra-configured RL training pipeline on TorchRL (see README)."""

from rlpipe.schema import register as _register_schemas

_register_schemas()
