"""The twin's control interval in compiled code: one call per control step, no Python per physics
step.

``stepper.c`` (built into the magnet plugin's library by ``bicast_sim.physics.plugin``) runs the
loop of ``Twin._advance_python`` — tips moved at every physics step (held through its substeps), Karnopp
friction switched and steps refined near walls and in fast motion, both decided once per chunk of
one or two steps — calling ``mj_step`` directly on the model and data that the
Python bindings own (their ``_address``). It rounds exactly as the Python loop does (the tests
compare the two bit for bit), so which one ran never changes a result.

A fatal MuJoCo error inside the compiled loop (``mju_error``: e.g. the arena exhausted) cannot be
turned into a Python exception across ctypes and ends the process; the warnings MuJoCo raises for an
unstable simulation are ordinary and are checked by ``Twin`` after the call, as before.
"""

from __future__ import annotations

import ctypes
import functools
from pathlib import Path

import mujoco
import numpy as np

_c_int2 = ctypes.c_int * 2


class StepperConfig(ctypes.Structure):
    """``BicastStepper`` of stepper.c (same fields, same order)."""

    _fields_ = (
        ("mocap", _c_int2),
        ("friction_geoms", _c_int2),
        ("dof_first", ctypes.c_int),
        ("ndof", ctypes.c_int),
        ("z_qpos", ctypes.c_int),
        ("wall_counter", ctypes.c_int),
        ("stick_slip", ctypes.c_int),
        ("wall_substeps", ctypes.c_int),
        ("fast_substeps", ctypes.c_int),
        ("mu_static", ctypes.c_double),
        ("mu_kinetic", ctypes.c_double),
        ("stick_speed", ctypes.c_double),
        ("half_length", ctypes.c_double),
        ("fast_speed", ctypes.c_double),
        ("off_lid_z", ctypes.c_double),
        ("base_dt", ctypes.c_double),
    )


@functools.cache
def _advance_function(library: Path):
    fn = ctypes.CDLL(str(library)).bicast_advance
    fn.restype = ctypes.c_int
    fn.argtypes = (
        ctypes.c_void_p,  # mjModel*
        ctypes.c_void_p,  # mjData*
        ctypes.POINTER(StepperConfig),
        ctypes.c_void_p,  # start (6,) doubles
        ctypes.c_void_p,  # delta (6,) doubles
        ctypes.c_int,  # physics steps
        ctypes.c_int,  # steps per chunk
        ctypes.c_void_p,  # scratch (ngeom,) doubles
    )
    return fn


class CompiledStepper:
    """Binds ``bicast_advance`` to one model and data (``library``: the built plugin library).

    Addresses are read at each call, never kept: a deep copy of the twin (model, data and this
    object copied together) steps its own copies."""

    def __init__(self, library: Path, model: mujoco.MjModel, data: mujoco.MjData, config):
        self._library = Path(library)
        _advance_function(self._library)  # fail here, not at the first step
        self._model, self._data = model, data
        self._config = config
        self._start = np.zeros(6)
        self._delta = np.zeros(6)
        self._scratch = np.zeros(model.ngeom)

    def advance(self, start: np.ndarray, delta: np.ndarray, n_steps: int, chunk: int) -> int:
        """``n_steps`` physics steps, decided in chunks of ``chunk``, the tips (``start``, ``delta``:
        (2, 3) mm) as in ``Twin.advance``; returns the number of ``mj_step`` calls (more than ``n_steps`` where
        steps were refined)."""
        self._start[:] = start.reshape(6)
        self._delta[:] = delta.reshape(6)
        return _advance_function(self._library)(
            self._model._address,
            self._data._address,
            ctypes.byref(self._config),
            self._start.ctypes.data,
            self._delta.ctypes.data,
            int(n_steps),
            int(chunk),
            self._scratch.ctypes.data,
        )
