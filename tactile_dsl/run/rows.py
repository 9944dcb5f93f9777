"""One recording row per control step, in the task frame, from preallocated buffers."""

from __future__ import annotations

from collections.abc import Callable

from ..compiled import FloatArray
from ..recording import RecordingWriter
from .native_cycle import ROW_BASE, Cycle

__all__ = ["RowWriter"]


class RowWriter:
    """Writes the row of :data:`~tactile_dsl.recording.BASE_COLUMNS` and the task-state columns.

    The base columns are the compiled cycle's (:meth:`Cycle.row`, bound to the writer's row
    buffer): the tip's position and orientation in the task frame (R_tᵀ (x − p), q̄ₜ ∗ q), the
    world-frame twist, measured wrench, desired wrench and x_d − p rotated into it (R_tᵀ v),
    τ, the primitive, μ and ρ; the task-state columns follow, then the row is committed.
    Nothing is allocated per row.
    """

    def __init__(
        self,
        writer: RecordingWriter,
        cycle: Cycle,
        task_state: list[Callable[[], float]],
    ) -> None:
        """``cycle``: the loop's compiled cycle, made with ``writer.row`` as its row;
        ``task_state`` gives the task-state columns, in order."""
        self.writer = writer
        self.cycle = cycle
        self.metric_fns = task_state

    def write(
        self,
        t: float,
        x_d: FloatArray,
        tau: FloatArray,
        primitive: int,
        mu: float,
        rho: float,
    ) -> None:
        """Append the row of time ``t`` [s], after the cycle's ``guard`` (which placed the tip
        in the task frame): ``x_d`` (3,) the set point [m], ``tau`` (7,) the command [Nm]."""
        self.cycle.row(t, x_d, tau, primitive, mu, rho)
        r = self.writer.row
        for i, fn in enumerate(self.metric_fns):
            r[ROW_BASE + i] = fn()
        self.writer.commit()
