"""What a sweep keeps of one run: :class:`RunRecord`, a line of ``runs.jsonl``.

A run ends in one of three ways: ``done`` (it ran; its summary says whether it succeeded),
``error`` (it raised: the skill refused a value, or a bug; the message kept) or ``crashed``
(its worker process died under it: a segmentation fault, the kernel's OOM killer). Only a
``done`` run with a successful summary is a success; the other two count as failures.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal

__all__ = ["RunRecord", "RunStatus"]

RunStatus = Literal["done", "error", "crashed"]


@dataclass(frozen=True)
class RunRecord:
    """One run's outcome: its id, cell, seed and varied values, how it ended, its summary
    (``summary.json``'s content; None unless ``done``), the error it raised or how its worker
    died, its wall time [s], the worker that ran it, and every override it ran with (``--set``
    texts: the sweep's fixed ones, a tune's θ, the cell's values)."""

    run_id: str
    cell: int
    seed: int
    values: dict[str, float]
    status: RunStatus
    summary: dict[str, Any] | None = None
    error: str | None = None
    elapsed_s: float = 0.0
    worker: str = ""
    overrides: list[str] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return (
            self.status == "done" and self.summary is not None and self.summary["success"] is True
        )

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RunRecord:
        return cls(
            run_id=str(d["run_id"]),
            cell=int(d["cell"]),
            seed=int(d["seed"]),
            values={str(k): float(v) for k, v in d["values"].items()},
            status=d["status"],
            overrides=[str(o) for o in d.get("overrides") or []],
            summary=d.get("summary"),
            error=d.get("error"),
            elapsed_s=float(d.get("elapsed_s", 0.0)),
            worker=str(d.get("worker", "")),
        )
