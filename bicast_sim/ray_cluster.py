"""A Ray session for the project's distributed runs: the study's trials (``study.ray_backend``) and the
dataset builds' shards (``datasets.common.run_shards``) on a local Ray instance or a cluster.

    with ray_session(address=None, workers=2) as cpus:     # a Ray instance of 2 CPUs started here
        pool = RayExecutor()
        future = pool.submit(fn, *args)                    # a concurrent.futures.Future

``address``: a running cluster ("HOST:PORT" of its head, or "auto"); without it a new local instance
of ``workers`` CPUs is started and stopped after (never a cluster that happens to run on this
machine). A session this process already holds (``ray.init`` by the caller) is used as it is and
left running. Every node needs bicast-sim (the same version) importable by Ray's workers; functions
sent as tasks must be module-level (Ray's workers import them by name).

Ray (``pip install 'bicast-sim[ray]'``) is imported only when a session is asked for.
"""

from __future__ import annotations

import contextlib
import logging
import socket
from collections.abc import Iterator
from concurrent.futures import Future

from bicast_sim.errors import BicastError


class RayUnavailable(BicastError, RuntimeError):
    """The ray backend was asked for but Ray cannot be imported or reached."""


def _ray():
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailable(
            "--backend ray needs Ray: pip install 'bicast-sim[ray]' (or use --backend local)"
        ) from exc
    return ray


def _check_reachable(address: str, timeout_s: float = 10.0) -> None:
    host, sep, port = address.rpartition(":")
    if not sep or not port.isdigit():
        raise RayUnavailable(
            f"--address must be HOST:PORT of the Ray head (or 'auto'), got {address!r}"
        )
    try:
        socket.create_connection((host, int(port)), timeout=timeout_s).close()
    except OSError as exc:
        raise RayUnavailable(f"could not reach the Ray cluster at {address}: {exc}") from exc


@contextlib.contextmanager
def ray_session(address: str | None = None, workers: int = 1) -> Iterator[int]:
    """Ray initialised for the block (module docstring); yields the cluster's CPU count."""
    ray = _ray()
    own = not ray.is_initialized()
    if own:
        if address and address != "auto":
            _check_reachable(address)  # Ray itself retries an unreachable head forever
        try:
            if address:
                ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
            else:
                ray.init(
                    address="local",  # a new instance, whatever cluster this machine runs
                    num_cpus=workers,
                    include_dashboard=False,
                    log_to_driver=False,
                    logging_level=logging.WARNING,
                )
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = address or "a local instance"
            raise RayUnavailable(
                f"could not start or reach the Ray cluster at {where}: {exc}"
            ) from exc
    try:
        yield max(1, int(ray.cluster_resources().get("CPU", 1)))
    finally:
        if own:
            ray.shutdown()


class RayExecutor:
    """``submit(fn, *args)`` as a one-CPU Ray task, returning a ``concurrent.futures.Future`` (so
    code written for a ``ProcessPoolExecutor`` waits on it unchanged). Use inside ``ray_session``."""

    def __init__(self):
        self._ray = _ray()
        self._remote: dict = {}

    def submit(self, fn, *args) -> Future:
        if fn not in self._remote:
            self._remote[fn] = self._ray.remote(num_cpus=1)(fn)
        return self._remote[fn].remote(*args).future()
