"""The Bi-CAST authority network: configuration, model, loss, temporal ensembling, checkpoints,
training, evaluation and the loss-weight search (see each module)."""

from bicast_sim.network.config import ConfigError, NetworkConfig, TrainConfig

__all__ = ["ConfigError", "NetworkConfig", "TrainConfig"]
