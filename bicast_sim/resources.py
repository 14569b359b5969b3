"""Find the data folders (assets/, envs/, policies/) from a checkout or from an installed wheel.

In a checkout (editable install) they sit beside the package at the repository root; a built wheel
carries them inside the package as ``bicast_sim/_data/<folder>`` (see pyproject.toml).
"""

from __future__ import annotations

from pathlib import Path

DATA_FOLDERS = ("assets", "envs", "policies")
_PACKAGE_DIR = Path(__file__).resolve().parent


def data_root(folder: str, package_dir: Path = _PACKAGE_DIR) -> Path:
    """Path of one data folder (``"assets"``, ``"envs"`` or ``"policies"``).

    The wheel layout wins over the checkout layout so that an installed copy never reads a stale
    checkout lying around it.
    """
    if folder not in DATA_FOLDERS:
        raise ValueError(f"unknown data folder {folder!r}; expected one of {DATA_FOLDERS}")
    for candidate in (package_dir / "_data" / folder, package_dir.parent / folder):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"data folder {folder!r} not found next to the package ({package_dir}); "
        "the installation is incomplete"
    )


def data_path(folder: str, name: str, package_dir: Path = _PACKAGE_DIR) -> Path:
    """Path of one file inside a data folder; a clear error when it is missing."""
    path = data_root(folder, package_dir) / name
    if not path.exists():
        available = sorted(p.name for p in data_root(folder, package_dir).iterdir())
        raise FileNotFoundError(f"{folder}/{name} not found; available: {available}")
    return path
