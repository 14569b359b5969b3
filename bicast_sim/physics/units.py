"""The simulator's unit system and the one boundary to SI.

Inside MuJoCo everything is **mm, g, s**: force unit µN (g·mm/s²), torque unit µN·mm, density
g/mm³, dynamic viscosity g/(mm·s) (= Pa·s numerically). SI would give a badly balanced mass matrix
(1.5e-5 kg against 3e-11 kg·m²) and MuJoCo's length-dimensioned defaults would mean other things.
Magnetics run in SI (``magnetics.py``) and are converted here.
"""

M_PER_MM = 1e-3
UN_PER_N = 1e6  # µN per N
UNMM_PER_NM = 1e9  # µN·mm per N·m
G_PER_KG = 1e3

GRAVITY_MM_S2 = 9810.0


def n_s_per_m_to_model(c: float) -> float:
    """Translational drag coefficient N·s/m → µN·s/mm (×1e3)."""
    return c * UN_PER_N * M_PER_MM


def n_m_s_to_model(c: float) -> float:
    """Rotational drag coefficient N·m·s → µN·mm·s (×1e9)."""
    return c * UNMM_PER_NM
