"""A Ray cluster (``--ray ADDRESS``, or ``auto`` for the one this machine belongs to).

Each run is one Ray task of :func:`~tactile_dsl.sweep.worker.execute` asking for one CPU, never
retried (a retried run would be a second run under the same id). The driver keeps at most twice
the cluster's CPUs in flight, so that an interrupted sweep abandons little, and waits on them
one at a time as they finish. A task whose worker died (``WorkerCrashedError``, a node lost, the
OOM killer) is reported ``crashed``; the run itself never raises (``execute`` keeps what it
raised in its record). Ray is an optional dependency: ``pip install 'tskill[ray]'``.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

from ...errors import TskillError
from ..plan import RunSpec
from ..worker import execute
from .base import Executor, OnDone, OnStart, crashed_record

__all__ = ["RayCluster"]

WAIT_S = 1.0  # [s] the longest wait for a task before looking again


def _ray() -> Any:
    try:
        import ray
    except ImportError:
        raise TskillError(
            "--ray needs Ray, an optional dependency: pip install 'tskill[ray]'"
        ) from None
    return ray


class RayCluster(Executor):
    """Runs as tasks on the Ray cluster at ``address``."""

    name = "ray"

    def __init__(self, address: str) -> None:
        self.address = address
        self._cpus = 0

    @property
    def workers(self) -> int:
        return self._cpus

    def describe(self) -> str:
        return f"the Ray cluster at {self.address} ({self._cpus} CPUs)"

    def connect(self) -> None:
        """Connect (raises :class:`~tactile_dsl.errors.TskillError` when no cluster answers)."""
        ray = _ray()
        if not ray.is_initialized():
            self._init(ray)
        self._cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))

    def _init(self, ray: Any) -> None:
        try:
            ray.init(
                address=self.address,
                logging_level=logging.WARNING,
                log_to_driver=False,
                configure_logging=False,
            )
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise TskillError(f"--ray {self.address}: no Ray cluster answered ({exc})") from None

    def run(self, specs: Sequence[RunSpec], on_start: OnStart, on_done: OnDone) -> None:
        ray = _ray()
        self.connect()
        task = ray.remote(num_cpus=1, max_retries=0)(execute)
        todo = deque(specs)
        flying: dict[Any, tuple[RunSpec, float]] = {}
        try:
            while todo or flying:
                while todo and len(flying) < 2 * self._cpus:
                    spec = todo.popleft()
                    flying[task.remote(spec)] = (spec, time.monotonic())
                    on_start(spec)
                ready, _ = ray.wait(list(flying), num_returns=1, timeout=WAIT_S)
                for ref in ready:
                    spec, t0 = flying.pop(ref)
                    try:
                        on_done(ray.get(ref))
                    except ray.exceptions.RayError as exc:
                        why = f"its Ray task failed: {type(exc).__name__}: {exc}".strip()
                        on_done(crashed_record(spec, why, time.monotonic() - t0, "ray"))
        finally:
            for ref in flying:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        ray = _ray()
        if ray.is_initialized():
            ray.shutdown()
