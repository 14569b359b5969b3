"""Offscreen rendering: the microscope view and its segmentation (``microscope``), episode videos
(``video``)."""

from bicast_sim.render.microscope import Microscope, RobotMasks

__all__ = ["Microscope", "RobotMasks"]
