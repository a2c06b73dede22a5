"""rlpipe: a Hydra-configured RL training pipeline on TorchRL, TensorDict and Gymnasium."""
