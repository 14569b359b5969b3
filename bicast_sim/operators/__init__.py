"""Synthetic operators and their interface to the platform: the grip-force intent pipeline (``fsr``)."""
