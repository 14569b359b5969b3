"""The compiled magnet plugin ``bicast.magnets``: build, load, and add it to an MjSpec.

``magnet_plugin.c`` (beside this file) is a MuJoCo passive engine plugin that computes exactly
the math of :func:`bicast_sim.physics.magnetics.wrench_on_magnets` (the reference, which the tests
hold it to) and adds each robot magnet's force and torque at its own site to ``qfrc_passive`` in
every step. ``stepper.c``, the twin's control interval in compiled code
(``bicast_sim.physics.stepper``), is built into the same library.

The plugin is tied to one exact MuJoCo version, so it is built on first use against the headers and
``libmujoco`` of the *installed* mujoco wheel, with the system C compiler, into a per-user cache::

    $BICAST_CACHE_DIR, else $XDG_CACHE_HOME/bicast_sim, else ~/.cache/bicast_sim
        libbicast_magnets-mujoco<version>-<hash of source, flags and compiler>.so
        libbicast_magnets-....so.sha256   (the SHA-256 of the built object, written after it)

The cache holds code this process executes, so it is private: the folder is created 0700 and
refused when another user owns it or others can write to it; the object is loaded only when its
SHA-256 is the one recorded when it was built (a file planted under its name, or a damaged one, is
rebuilt first). The compiler's identity (its path and ``--version``) is part of the name, so
another compiler builds its own object. When the cache cannot be used (a file where the folder
should be, a read-only or foreign folder, no compiler), ``MagnetPluginUnavailable`` says why and
``magnetics="auto"`` falls back to the Python magnetics with one warning; the failure is kept for
the process, so that later models do not try again.

Typical use::

    spec = mujoco.MjSpec()  # ... tips as mocap bodies with sites, a robot body with magnet sites
    add_magnet_plugin(spec, ["tip_a", "tip_b"], ["head", "tail"], TIP_MAGNET, ROBOT_MAGNET)
    model = spec.compile()
    data = mujoco.MjData(model)  # a missing site or bad number fails here, naming it

Units: the model's length unit is ``length_unit_m`` (1e-3 for our mm-g-s models) and its force unit
``force_unit_N`` (1e-6, µN, for mm-g-s); torques are in force_unit · length_unit (µN·mm).
Each site's z axis is the magnetisation direction (north side), its origin the magnet centre.
Passive plugins are skipped when both the spring and the damper flags of ``opt.disableflags`` are
set.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path

import mujoco
import numpy as np

from bicast_sim.errors import BicastError
from bicast_sim.fileio import digest_matches, digest_path, private_dir, record_digest
from bicast_sim.physics.magnetics import ROBOT_MAGNET, TIP_MAGNET, CylinderMagnet

logger = logging.getLogger(__name__)

PLUGIN_NAME = "bicast.magnets"
SOURCE_PATH = Path(__file__).with_name("magnet_plugin.c")
# The twin's compiled control-interval loop (``bicast_sim.physics.stepper``), built into the same
# library: one build, one cache entry, one load.
STEPPER_SOURCE_PATH = Path(__file__).with_name("stepper.c")
# -fexceptions: mju_error (a C++ throw in the Python bindings) may unwind through init.
# -ffp-contract=off: no fused multiply-adds, so the compiled stepper rounds as its numpy reference.
_CFLAGS = (
    "-O2",
    "-fPIC",
    "-shared",
    "-fexceptions",
    "-std=c99",
    "-D_DEFAULT_SOURCE",
    "-ffp-contract=off",
)

_lock = threading.Lock()
_loaded_path: Path | None = None
# Why the cache folder of this process could not give a plugin (folder → error): not tried again.
_failures: dict[Path, MagnetPluginUnavailable] = {}


class MagnetPluginUnavailable(BicastError, RuntimeError):
    """The magnet plugin could not be built or loaded (no compiler, compile error, load failure)."""


def cache_dir() -> Path:
    """Build folder: $BICAST_CACHE_DIR, $XDG_CACHE_HOME/bicast_sim or ~/.cache/bicast_sim."""
    if os.environ.get("BICAST_CACHE_DIR"):
        return Path(os.environ["BICAST_CACHE_DIR"]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "bicast_sim"


def _mujoco_paths() -> tuple[Path, Path]:
    """(include dir holding mujoco/mujoco.h, libmujoco shared library) of the installed wheel."""
    include = Path(mujoco.HEADERS_DIR).parent
    package = Path(mujoco.__file__).parent
    version = mujoco.__version__
    candidates = [package / f"libmujoco.so.{version}", package / f"libmujoco.{version}.dylib"]
    library = next((p for p in candidates if p.is_file()), None)
    if not (include / "mujoco" / "mujoco.h").is_file() or library is None:
        raise MagnetPluginUnavailable(
            f"cannot build {PLUGIN_NAME}: the mujoco {version} wheel at {package} lacks its "
            f"headers or libmujoco (looked for {', '.join(p.name for p in candidates)})"
        )
    return include, library


def _find_compiler() -> list[str]:
    """The C compiler: $CC, else Python's configured CC, else cc/gcc/clang on PATH."""
    configured = [os.environ.get("CC"), sysconfig.get_config_var("CC")]
    for entry in configured:
        if entry:
            argv = shlex.split(entry)
            if argv and shutil.which(argv[0]):
                return argv
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    raise MagnetPluginUnavailable(
        f"cannot build {PLUGIN_NAME}: no C compiler found ($CC, sysconfig CC, cc, gcc, clang); "
        "install one (e.g. apt-get install gcc) or set CC"
    )


@functools.cache
def _compiler_identity(argv: tuple[str, ...]) -> str:
    """The compiler's resolved path and the first line of its ``--version`` (part of the cache key:
    another compiler, or an upgraded one, builds its own object)."""
    path = shutil.which(argv[0]) or argv[0]
    try:
        result = subprocess.run(
            [*argv, "--version"], capture_output=True, text=True, check=False, timeout=30
        )
        version = (result.stdout or result.stderr).strip().splitlines()[:1]
    except (OSError, subprocess.TimeoutExpired):
        version = []
    return " ".join([os.path.realpath(path), *argv[1:], *version])


def plugin_library_path() -> Path:
    """Where the build of the current source for the installed mujoco and the compiler found lives
    (may not exist yet)."""
    digest = hashlib.sha256(SOURCE_PATH.read_bytes())
    digest.update(STEPPER_SOURCE_PATH.read_bytes())
    digest.update(" ".join(_CFLAGS).encode())
    digest.update(sys.platform.encode())
    digest.update(_compiler_identity(tuple(_find_compiler())).encode())
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    name = f"libbicast_magnets-mujoco{mujoco.__version__}-{digest.hexdigest()[:16]}{suffix}"
    return cache_dir() / name


def _build(target: Path) -> None:
    include, library = _mujoco_paths()
    compiler = _find_compiler()
    # Compile to a private temporary name, then rename: concurrent builders never see half a file.
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:  # a read-only or vanished cache folder
        raise MagnetPluginUnavailable(
            f"cannot build {PLUGIN_NAME} in {target.parent}: {exc.strerror or exc}"
        ) from None
    os.close(fd)
    tmp = Path(tmp_name)
    argv = [
        *compiler,
        *_CFLAGS,
        f"-I{include}",
        str(SOURCE_PATH),
        str(STEPPER_SOURCE_PATH),
        "-o",
        str(tmp),
        str(library),
        "-lm",
    ]
    if sys.platform == "darwin":
        argv.insert(len(compiler), "-dynamiclib")
    try:
        logger.info("building %s: %s", PLUGIN_NAME, " ".join(argv))
        result = subprocess.run(argv, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise MagnetPluginUnavailable(
                f"cannot build {PLUGIN_NAME}: `{' '.join(argv)}` failed "
                f"(exit {result.returncode}):\n{result.stderr.strip()}"
            )
        os.chmod(tmp, 0o700)
        os.replace(tmp, target)
        record_digest(target, mode=0o600)  # last: an object without its record is never loaded
    except OSError as exc:
        raise MagnetPluginUnavailable(f"cannot build {PLUGIN_NAME}: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)


def ensure_magnet_plugin() -> Path:
    """Build (first use) and load (once per process) the plugin; return the library's path.

    Raises MagnetPluginUnavailable with one clear message when it cannot be built or loaded.
    """
    global _loaded_path
    with _lock:
        if _loaded_path is not None:
            return _loaded_path
        folder = cache_dir()
        if folder in _failures:
            raise _failures[folder]
        try:
            _loaded_path = _load()
        except MagnetPluginUnavailable as exc:
            _failures[folder] = exc
            raise
        return _loaded_path


def _load() -> Path:
    """Build when needed, verify, load (``ensure_magnet_plugin`` holds the lock)."""
    folder = cache_dir()
    try:
        private_dir(folder)
    except OSError as exc:
        raise MagnetPluginUnavailable(
            f"cannot use the plugin cache {folder}: {exc}; set BICAST_CACHE_DIR to a private folder"
        ) from None
    target = plugin_library_path()
    if not digest_matches(target):
        if target.exists() or digest_path(target).exists():
            logger.warning(
                "%s in %s does not match its recorded SHA-256: rebuilding it", target.name, folder
            )
        _build(target)
        if not digest_matches(target):
            raise MagnetPluginUnavailable(
                f"cannot load {PLUGIN_NAME}: {target} changed while it was being built"
            )
    try:
        # dlopen first through ctypes: a load failure then raises with the loader's own message.
        ctypes.CDLL(str(target))
        mujoco.mj_loadPluginLibrary(str(target))
    except Exception as exc:  # OSError from dlopen, mujoco.FatalError from registration
        raise MagnetPluginUnavailable(f"cannot load {PLUGIN_NAME} from {target}: {exc}") from exc
    logger.debug("loaded %s from %s", PLUGIN_NAME, target)
    return target


def _site_list(names: Sequence[str], what: str) -> str:
    if isinstance(names, str):
        names = names.split()
    names = list(names)
    if not names or any(not n or any(ch.isspace() for ch in n) for n in names):
        raise ValueError(
            f"{what} must be a non-empty list of site names without spaces, got {names!r}"
        )
    return " ".join(names)


def add_magnet_plugin(
    spec: mujoco.MjSpec,
    tip_sites: Sequence[str],
    magnet_sites: Sequence[str],
    tip_magnet: CylinderMagnet = TIP_MAGNET,
    robot_magnet: CylinderMagnet = ROBOT_MAGNET,
    length_unit_m: float = 1e-3,
    force_unit_N: float = 1e-6,
    name: str = "magnets",
) -> mujoco.MjsPlugin:
    """Add a ``bicast.magnets`` instance (extension level: computed every step) to ``spec``.

    tip_sites: sites whose z axis is each tip magnet's magnetisation (normally on mocap bodies);
    magnet_sites: the robot magnets' sites (on the robot body). The site names are resolved when an
    MjData is made, so the sites may be added to the spec after this call.
    """
    for label, value in (("length_unit_m", length_unit_m), ("force_unit_N", force_unit_N)):
        if not (float(value) > 0 and float(value) != float("inf")):
            raise ValueError(f"{label} must be finite and > 0, got {value!r}")
    config = {
        "tip_sites": _site_list(tip_sites, "tip_sites"),
        "magnet_sites": _site_list(magnet_sites, "magnet_sites"),
        "tip_diameter_mm": repr(float(tip_magnet.diameter_mm)),
        "tip_length_mm": repr(float(tip_magnet.length_mm)),
        "tip_remanence_T": repr(float(tip_magnet.remanence_T)),
        "magnet_diameter_mm": repr(float(robot_magnet.diameter_mm)),
        "magnet_length_mm": repr(float(robot_magnet.length_mm)),
        "magnet_remanence_T": repr(float(robot_magnet.remanence_T)),
        "length_unit_m": repr(float(length_unit_m)),
        "force_unit_N": repr(float(force_unit_N)),
    }
    ensure_magnet_plugin()
    spec.activate_plugin(PLUGIN_NAME)
    plugin = spec.add_plugin(name=name, plugin_name=PLUGIN_NAME, active=True)
    plugin.config = config
    return plugin


@functools.cache
def _wrench_function(library: Path):
    fn = ctypes.CDLL(str(library)).bicast_magnet_wrench
    fn.restype = ctypes.c_int
    fn.argtypes = (ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int)
    return fn


class PluginWrench:
    """The wrench plugin instance ``instance`` of ``data`` would apply now, read without applying it
    (``bicast_magnet_wrench`` of magnet_plugin.c, through ctypes): the monitoring value at the cost
    of the compiled math (a few µs) instead of the numpy reference's. Call ``mj_kinematics`` first:
    it reads the site poses in ``data``."""

    def __init__(self, data: mujoco.MjData, n_magnets: int, instance: int = 0):
        self._library = ensure_magnet_plugin()
        _wrench_function(self._library)
        self._data, self._instance = data, int(instance)  # addresses read at each call
        self._force = np.zeros((n_magnets, 3))
        self._torque = np.zeros((n_magnets, 3))

    def __call__(self) -> tuple[np.ndarray, np.ndarray]:
        """(force (n, 3) µN, torque (n, 3) µN·mm) on each magnet at its centre, model units."""
        n = _wrench_function(self._library)(
            self._data._address,
            self._instance,
            self._force.ctypes.data,
            self._torque.ctypes.data,
            len(self._force),
        )
        if n != len(self._force):
            raise MagnetPluginUnavailable(
                f"plugin instance {self._instance} reports {n} magnets, expected {len(self._force)}"
            )
        return self._force.copy(), self._torque.copy()
