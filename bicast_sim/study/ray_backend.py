"""Trials as Ray tasks: the study on a local or remote Ray cluster (``benchmark --backend ray``).

    benchmark --backend ray --workers 2 --out study/                   # a Ray instance started here
    ray start --head --port 6379 --num-cpus 16                         # on the head machine
    benchmark --backend ray --address HEAD_IP:6379 --out study/        # every CPU of the cluster

Each trial is one Ray task of one CPU that runs ``study.benchmark.run_one`` and returns the trial's record
(metrics row and trajectory arrays) to this process, which stores it under ``DIR/trials/`` at once,
exactly as the local runner does; so the results (``trials.csv`` byte for byte) do not depend on the
backend, and an interrupted study resumes with either. Trials run wherever the cluster has a free
CPU; every node needs bicast-sim (the same version) importable by Ray's workers, with its data
folders (an editable install of the same checkout, or the same wheel). A cluster that uses Ray's
token authentication needs its token in this process's environment, as Ray's documentation says
(``RAY_AUTH_MODE=token`` and the token).

Ray (``pip install 'bicast-sim[ray]'``) is imported only when this backend is asked for; the session
itself is ``bicast_sim.ray_cluster``'s (the dataset builds use it too).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable

from bicast_sim.ray_cluster import RayUnavailable, ray_session

__all__ = ["RayUnavailable", "run_trials"]

log = logging.getLogger(__name__)


def run_trials(
    run_one: Callable[[object, object], dict],
    config,
    specs: Iterable,
    on_done: Callable[[object, dict], None],
    address: str | None = None,
    workers: int = 1,
) -> None:
    """Run ``run_one(config, spec)`` for each of ``specs`` as a Ray task (a module-level function:
    Ray's workers import it by name) and call ``on_done(spec, record)`` in this process as each one
    finishes (in completion order). ``address``: a running cluster ("HOST:PORT" of its head, or
    "auto"); without it a Ray instance of ``workers`` CPUs is started here and stopped after.
    A Ray session this process already holds (``ray.init`` by the caller) is used as it is."""
    specs = list(specs)
    if not specs:
        return
    with ray_session(address, workers) as cpus:
        import ray

        log.info("ray: %s CPUs for %d trials", cpus, len(specs))
        task = ray.remote(num_cpus=1)(run_one)
        config_ref = ray.put(config)
        pending = {task.remote(config_ref, spec): spec for spec in specs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                on_done(pending.pop(ref), ray.get(ref))
