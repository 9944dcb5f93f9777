"""A demonstration as teaching sees it: the tool tip's pose and the contact wrench on one uniform
time base, in the task frame, whatever it was recorded in.

Sources (:func:`load_demonstration`):

- a directory written by ``tskill run`` or ``tskill record`` (its ``recording.tsrec``), or the
  recording file itself;
- the CSV of ``tskill export`` (its columns ``t,x,y,z,qw,qx,qy,qz,fx,fy,fz,mx,my,mz``, any more
  ignored);
- a ROS 2 bag directory (sqlite3 or MCAP), through :mod:`tactile_dsl.teach.rosbag`.

The wrench is the one the tool exerts on the workpiece (the sign of a desired force f_d: pressing
down is −z), torques about the tool tip. Quaternions (w, x, y, z), sign-continuous.

Every source is checked the same way (:func:`check_demonstration`): finite, uniformly sampled
without gaps, long enough, unit quaternions; each problem is a :class:`DemonstrationError` that
names the file and, where there is one, the time.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..compiled import FloatArray
from ..errors import TskillError
from ..recording import RECORDING_NAME, read_recording
from ..scene_catalog import SCENE_METRICS

__all__ = [
    "MIN_DURATION_S",
    "Demonstration",
    "DemonstrationError",
    "check_demonstration",
    "load_demonstration",
]

MIN_DURATION_S = 0.5  # shorter than this is not a demonstration of anything [s]
GAP_FACTOR = 2.5  # a time step longer than this many nominal steps is a gap (a lost sample)
CSV_NEEDED = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "fx", "fy", "fz", "mx", "my", "mz")


class DemonstrationError(TskillError):
    """A recording that cannot be taught from, and why."""


@dataclass(frozen=True)
class Demonstration:
    """Pose and wrench samples on one uniform time base, task frame."""

    source: str  # what it was read from (a path; for a bag, the topics too)
    t: FloatArray  # (N,) [s], starting at 0, uniform step dt
    position: FloatArray  # (N, 3) tool-tip position [m]
    quaternion: FloatArray  # (N, 4) tool-tip orientation (w, x, y, z)
    wrench: FloatArray  # (N, 6) the tool on the workpiece [N, Nm], about the tip
    scene: str | None = None  # the simulated scene it was recorded in, when known
    tool: dict[str, Any] | None = None  # the tool it was recorded with, when known
    meta: dict[str, Any] = field(default_factory=dict)  # anything else the source said

    @property
    def dt(self) -> float:
        """The sample period [s] (uniform once loaded: :func:`load_demonstration` resamples)."""
        return float(np.median(np.diff(self.t))) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def force(self) -> FloatArray:
        """|f| per sample [N]."""
        out: FloatArray = np.linalg.norm(self.wrench[:, :3], axis=1)
        return out


def check_demonstration(demo: Demonstration) -> Demonstration:
    """Raise :class:`DemonstrationError` for what teaching cannot use; return ``demo``."""
    src, t = demo.source, demo.t
    n = len(t)
    if n < 2:
        raise DemonstrationError(f"{src}: the recording has {n} sample(s): nothing to teach from")
    shapes = {"position": 3, "quaternion": 4, "wrench": 6}
    for name, width in shapes.items():
        arr = getattr(demo, name)
        if arr.shape != (n, width):
            raise DemonstrationError(
                f"{src}: {name} has shape {arr.shape}, expected ({n}, {width})"
            )
    for name, arr in (("t", t[:, None]), *((k, getattr(demo, k)) for k in shapes)):
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            at = f"t = {t[i]:.3f} s" if math.isfinite(t[i]) else f"sample {i}"
            raise DemonstrationError(
                f"{src}: {name} is not finite (NaN or inf) at {at}, {int(bad.sum())} sample(s) in "
                "all: a recording with holes cannot be taught from"
            )
    steps = np.diff(t)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise DemonstrationError(f"{src}: time does not increase at t = {t[i]:.6f} s")
    dt = float(np.median(steps))
    gaps = steps > GAP_FACTOR * dt
    if gaps.any():
        i = int(np.argmax(gaps))
        raise DemonstrationError(
            f"{src}: a gap of {steps[i]:.4f} s at t = {t[i]:.3f} s (the samples are {dt:.4f} s "
            f"apart elsewhere; {int(gaps.sum())} gap(s) in all): the demonstration is incomplete"
        )
    if demo.duration < MIN_DURATION_S:
        raise DemonstrationError(
            f"{src}: {demo.duration:.3f} s long, too short to teach from (at least "
            f"{MIN_DURATION_S:g} s)"
        )
    norms = np.linalg.norm(demo.quaternion, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-3):
        i = int(np.argmax(np.abs(norms - 1.0) > 1e-3))
        raise DemonstrationError(
            f"{src}: the orientation at t = {t[i]:.3f} s is not a unit quaternion "
            f"(norm {norms[i]:.4f})"
        )
    return demo


def _continuous(q: FloatArray) -> FloatArray:
    """Unit quaternions with the sign of each chosen to follow the previous (q and −q are one
    rotation)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    flips = np.sign(np.einsum("ij,ij->i", q[1:], q[:-1]))
    flips[flips == 0] = 1.0
    sign = np.concatenate(([1.0], np.cumprod(flips)))
    out: FloatArray = q * sign[:, None]
    return out


def _from_recording(path: Path) -> Demonstration:
    rec = read_recording(path)
    cols = rec.columns
    need = [c for c in CSV_NEEDED if c not in cols]
    if need:
        raise DemonstrationError(f"{rec.path}: the recording lacks the column(s) {', '.join(need)}")
    data = rec.data
    idx = [cols.index(c) for c in CSV_NEEDED]
    block = data[:, idx]
    if not len(block):
        raise DemonstrationError(f"{rec.path}: the recording has no samples")
    t = block[:, 0] - block[0, 0]
    head = rec.header
    meta: dict[str, Any] = {
        k: head[k]
        for k in ("skill", "skill_file", "task_frame", "operator", "gains", "settings")
        if k in head
    }
    scene = head.get("scene")
    if isinstance(scene, str) and scene in SCENE_METRICS and f"task.{SCENE_METRICS[scene]}" in cols:
        metric = SCENE_METRICS[scene]
        meta["final_metric"] = (metric, float(data[-1, cols.index(f"task.{metric}")]))
    return Demonstration(
        source=str(rec.path),
        t=t,
        position=block[:, 1:4].copy(),
        quaternion=block[:, 4:8].copy(),
        wrench=block[:, 8:14].copy(),
        scene=scene,
        tool=head.get("tool"),
        meta=meta,
    )


def _from_csv(path: Path) -> Demonstration:
    try:
        with open(path, encoding="utf-8", newline="") as f:
            reader = csv.reader(f)
            try:
                names = [c.strip() for c in next(reader)]
            except StopIteration:
                raise DemonstrationError(f"{path}: the CSV is empty") from None
            missing = [c for c in CSV_NEEDED if c not in names]
            if missing:
                raise DemonstrationError(
                    f"{path}:1: the CSV lacks the column(s) {', '.join(missing)} (a demonstration "
                    f"needs {','.join(CSV_NEEDED)}; found {','.join(names)})"
                )
            idx = [names.index(c) for c in CSV_NEEDED]
            rows: list[list[float]] = []
            for line_no, row in enumerate(reader, start=2):
                if not row:
                    continue
                try:
                    rows.append([float(row[i]) for i in idx])
                except (ValueError, IndexError):
                    raise DemonstrationError(
                        f"{path}:{line_no}: not a number in the columns "
                        f"{','.join(CSV_NEEDED)}: {','.join(row)[:80]}"
                    ) from None
    except UnicodeDecodeError:
        raise DemonstrationError(f"{path}: not a text CSV file") from None
    if not rows:
        raise DemonstrationError(f"{path}: the CSV has a header but no samples")
    block = np.array(rows)
    return Demonstration(
        source=str(path),
        t=block[:, 0] - block[0, 0],
        position=block[:, 1:4],
        quaternion=block[:, 4:8],
        wrench=block[:, 8:14],
    )


def load_demonstration(
    path: str | Path,
    *,
    pose_topic: str | None = None,
    wrench_topic: str | None = None,
) -> Demonstration:
    """Read and check a demonstration from a run/record directory, a ``.tsrec`` file, an
    exported CSV or a ROS 2 bag directory (see the module docstring)."""
    p = Path(path)
    if not p.exists():
        raise DemonstrationError(f"{p}: no such file or directory")
    if p.is_dir() and (p / RECORDING_NAME).exists():
        demo = _from_recording(p / RECORDING_NAME)
    elif (p.is_dir() and (p / "metadata.yaml").exists()) or p.suffix in (".mcap", ".db3"):
        from .rosbag import DEFAULT_POSE_TOPIC, DEFAULT_WRENCH_TOPIC, read_bag

        demo = read_bag(
            p,
            pose_topic=pose_topic or DEFAULT_POSE_TOPIC,
            wrench_topic=wrench_topic or DEFAULT_WRENCH_TOPIC,
        )
    elif p.is_dir():
        raise DemonstrationError(
            f"{p}: neither a run directory (no {RECORDING_NAME}) nor a ROS 2 bag (no metadata.yaml)"
        )
    elif p.suffix == ".csv":
        demo = _from_csv(p)
    else:
        demo = _from_recording(p)
    demo = check_demonstration(demo)
    return _uniform(
        Demonstration(
            demo.source,
            demo.t,
            demo.position,
            _continuous(demo.quaternion),
            demo.wrench,
            demo.scene,
            demo.tool,
            demo.meta,
        )
    )


def _uniform(demo: Demonstration) -> Demonstration:
    """The demonstration on a uniform time base at its median sample period (linear
    interpolation; normalised for the quaternions, which are sign-continuous); as it is when it
    already is uniform to 1 µs."""
    dt = demo.dt
    t = demo.t
    if np.all(np.abs(np.diff(t) - dt) <= 1e-6):
        return demo
    n = int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    grid = t[0] + dt * np.arange(n)

    def interp(a: FloatArray) -> FloatArray:
        out: FloatArray = np.column_stack([np.interp(grid, t, a[:, k]) for k in range(a.shape[1])])
        return out

    q = interp(demo.quaternion)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Demonstration(
        demo.source,
        grid - grid[0],
        interp(demo.position),
        q,
        interp(demo.wrench),
        demo.scene,
        demo.tool,
        {**demo.meta, "resampled_from_irregular": True},
    )
