"""Where a sweep's runs are made: the :class:`~.base.Executor` contract and its variants, the
worker processes of this machine (:mod:`.local`) and a Ray cluster (:mod:`.ray_cluster`).
:func:`open_executor` is the one place a variant is chosen."""

from __future__ import annotations

import os

from .base import Executor, OnDone, OnStart
from .local import LocalPool
from .ray_cluster import RayCluster

__all__ = [
    "Executor",
    "LocalPool",
    "OnDone",
    "OnStart",
    "RayCluster",
    "default_workers",
    "open_executor",
]


def default_workers() -> int:
    """One worker per core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def open_executor(workers: int | None = None, ray: str | None = None) -> Executor:
    """The Ray cluster at ``ray`` (connected now, so that a wrong address fails before any
    run), else ``workers`` processes here (default: one per core)."""
    if ray is not None:
        cluster = RayCluster(ray)
        cluster.connect()
        return cluster
    return LocalPool(workers if workers is not None else default_workers())
