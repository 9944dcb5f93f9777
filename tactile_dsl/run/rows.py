"""One recording row per control step, in the task frame, from preallocated buffers."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..compiled import FloatArray
from ..control.impedance import ControllerInput, ImpedanceController
from ..geometry import quat_to_matrix
from ..recording import RecordingWriter

__all__ = ["RowWriter"]


class RowWriter:
    """Writes the row of :data:`~tactile_dsl.recording.BASE_COLUMNS` and the task-state columns.

    The seven world-frame 3-vectors of a row (twist, measured wrench, desired wrench,
    x_d − p) are rows of one (7, 3) buffer, rotated into the task frame by one product written
    straight into the row (V Rₜ = (Rₜᵀ v)ᵀ for each row v); nothing is allocated per row.
    """

    def __init__(
        self,
        writer: RecordingWriter,
        task_position: FloatArray,
        task_quaternion: FloatArray,
        ctl: ImpedanceController,
        inp: ControllerInput,
        wrench: FloatArray,
        task_state: list[Callable[[], float]],
    ) -> None:
        """``task_position`` (3,) [m] and ``task_quaternion`` (4,) (w, x, y, z): the task frame
        in the world; ``wrench`` (6,) the measured wrench (world) read each row;
        ``task_state`` gives the task-state columns, in order."""
        self.writer = writer
        self.rt = quat_to_matrix(task_quaternion)
        self.inp = inp
        self.ctl = ctl
        self.wrench = wrench
        self.task_position = task_position
        self.metric_fns = task_state
        self.vectors = np.zeros((7, 3))
        self._flat = self.vectors.reshape(-1)
        self._offset = self.vectors[6]
        self.out = writer.row[8:29].reshape(7, 3)  # a view: the product lands in the row
        w, x, y, z = (float(c) for c in task_quaternion)
        self.task_conj = (w, -x, -y, -z)  # q̄ₜ

    def write(
        self,
        t: float,
        local: FloatArray,
        quat: FloatArray,
        tau: FloatArray,
        primitive: int,
        mu: float,
        rho: float,
    ) -> None:
        """Append the row of time ``t`` [s]: ``local`` (3,) the tip position in the task frame
        [m], ``quat`` (4,) its world orientation, ``tau`` (7,) the command [Nm]."""
        r = self.writer.row
        r[0] = t
        r[1:4] = local
        # orientation in the task frame: q̄ₜ ∗ q (scalar arithmetic: once per control step)
        w0, x0, y0, z0 = self.task_conj
        w1, x1, y1, z1 = quat.tolist()
        r[4:8] = (
            w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
            w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
            w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
            w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1,
        )
        v = self._flat
        v[0:6] = self.ctl.state.twist
        v[6:12] = self.wrench
        v[12:18] = self.inp.f_d
        np.subtract(self.inp.x_d, self.task_position, out=self._offset)
        np.dot(self.vectors, self.rt, out=self.out)
        r[29:36] = tau
        r[36:39] = (primitive, mu, rho)
        for i, fn in enumerate(self.metric_fns):
            r[39 + i] = fn()
        self.writer.commit()
