"""bicast-sim: a MuJoCo digital twin of bimanual magnetic millirobot micromanipulation (Bi-CAST).

Layers (dependency direction physics → envs → control/operators → study):
- ``bicast_sim.phantom``: phantom files, lumen geometry, masks, centerline graph, wall distance.
- ``bicast_sim.physics``: magnetics, platform and robot model (MjSpec), the simulator.
"""

__version__ = "0.1.0"
