"""Build the project's small C libraries on first use into a private per-user cache, and load them.

Two libraries are built from C sources shipped in the package: the magnet plugin with the twin's
compiled stepper (``bicast_sim.physics.plugin``, linked against the installed mujoco wheel) and the
phantom's nearest-edge kernel (``bicast_sim.phantom.native_edges``, plain C). Both go through here::

    $BICAST_CACHE_DIR, else $XDG_CACHE_HOME/bicast_sim, else ~/.cache/bicast_sim
        lib<name>-<hash of sources, flags and compiler>.so   (+ .sha256: its digest, written last)

The cache holds code this process executes, so it is private: the folder is created 0700 and
refused when another user owns it or others can write to it; an object is used only when its
SHA-256 is the one recorded when it was built (a planted or damaged file is rebuilt first). The
compiler's identity (its path and ``--version``) is part of the name, so another compiler builds
its own object. Failures raise ``NativeUnavailable`` (or the caller's subclass) with one message
that says why.
"""

from __future__ import annotations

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
from collections.abc import Sequence
from pathlib import Path

from bicast_sim.errors import BicastError
from bicast_sim.fileio import digest_matches, digest_path, private_dir, record_digest

logger = logging.getLogger(__name__)

# -ffp-contract=off: no fused multiply-adds, so compiled kernels round as their numpy references.
CFLAGS = ("-O2", "-fPIC", "-shared", "-std=c99", "-D_DEFAULT_SOURCE", "-ffp-contract=off")


class NativeUnavailable(BicastError, RuntimeError):
    """A compiled library could not be built or loaded (no compiler, compile error, cache refused)."""


def cache_dir() -> Path:
    """Build folder: $BICAST_CACHE_DIR, $XDG_CACHE_HOME/bicast_sim or ~/.cache/bicast_sim."""
    if os.environ.get("BICAST_CACHE_DIR"):
        return Path(os.environ["BICAST_CACHE_DIR"]).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "bicast_sim"


def find_compiler(what: str, error: type[NativeUnavailable] = NativeUnavailable) -> list[str]:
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
    raise error(
        f"cannot build {what}: no C compiler found ($CC, sysconfig CC, cc, gcc, clang); "
        "install one (e.g. apt-get install gcc) or set CC"
    )


@functools.cache
def compiler_identity(argv: tuple[str, ...]) -> str:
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


def library_path(
    stem: str, sources: Sequence[Path], flags: Sequence[str], compiler: Sequence[str]
) -> Path:
    """Where the build of these sources with these flags and this compiler lives (may not exist):
    ``lib<stem>-<16 hex digits>.so`` in ``cache_dir()``."""
    digest = hashlib.sha256()
    for source in sources:
        digest.update(Path(source).read_bytes())
    digest.update(" ".join(flags).encode())
    digest.update(sys.platform.encode())
    digest.update(compiler_identity(tuple(compiler)).encode())
    suffix = ".dylib" if sys.platform == "darwin" else ".so"
    return cache_dir() / f"lib{stem}-{digest.hexdigest()[:16]}{suffix}"


def compile_library(
    target: Path,
    sources: Sequence[Path],
    what: str,
    compiler: Sequence[str],
    flags: Sequence[str] = CFLAGS,
    link: Sequence[str] = (),
    error: type[NativeUnavailable] = NativeUnavailable,
) -> None:
    """Compile ``sources`` into ``target`` (through a private temporary name, then a rename:
    concurrent builders never see half a file) and record its digest last."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:  # a read-only or vanished cache folder
        raise error(f"cannot build {what} in {target.parent}: {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    argv = [*compiler, *flags, *map(str, sources), "-o", str(tmp), *link, "-lm"]
    if sys.platform == "darwin":
        argv.insert(len(compiler), "-dynamiclib")
    try:
        logger.info("building %s: %s", what, " ".join(argv))
        result = subprocess.run(argv, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise error(
                f"cannot build {what}: `{' '.join(argv)}` failed "
                f"(exit {result.returncode}):\n{result.stderr.strip()}"
            )
        os.chmod(tmp, 0o700)
        os.replace(tmp, target)
        record_digest(target, mode=0o600)  # last: an object without its record is never loaded
    except OSError as exc:
        raise error(f"cannot build {what}: {exc}") from exc
    finally:
        tmp.unlink(missing_ok=True)


def verified_build(
    target_for, build, what: str, error: type[NativeUnavailable] = NativeUnavailable
) -> Path:
    """The verified object for the current sources: the private cache folder checked, the object
    (``target_for()``) rebuilt by ``build(target)`` unless its digest matches; its path."""
    folder = cache_dir()
    try:
        private_dir(folder)
    except OSError as exc:
        raise error(
            f"cannot use the build cache {folder}: {exc}; set BICAST_CACHE_DIR to a private folder"
        ) from None
    target = target_for()
    if not digest_matches(target):
        if target.exists() or digest_path(target).exists():
            logger.warning(
                "%s in %s does not match its recorded SHA-256: rebuilding it", target.name, folder
            )
        build(target)
        if not digest_matches(target):
            raise error(f"cannot load {what}: {target} changed while it was being built")
    return target
