"""Datasets rendered from the twin: the authority dataset (LeRobot v3.0 layout, with the torch
``AuthorityWindows``) and the tracking dataset (YOLO segmentation format)."""

from bicast_sim.datasets.common import DatasetError

__all__ = ["DatasetError"]
