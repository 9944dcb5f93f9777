"""A sweep's throughput: the same runs with one local worker and with N, the ratio of their
wall times (a benchmark, not a test: the machines are shared and noisy).

    .venv/bin/python benchmarks/sweep_throughput.py [--skill skills/press.yaml] [--workers 2]
        [--vary scene.stiffness_n_m=5000,10000,15000,20000] [--seeds 2] [--json]

Each configuration sweeps into a fresh temporary directory (nothing resumed), so both make
every run, worker start-up included; the order alternates (1, N, N, 1 with ``--repeat 2``) and
each configuration's median is taken. The runs' summaries are checked equal between the two
(wall-clock fields aside): a pool that changed the physics would not be faster, it would be
wrong.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from tactile_dsl.sweep import LocalPool, build_plan, parse_seeds, parse_vary, run_sweep

ROOT = Path(__file__).resolve().parent.parent
WALL_CLOCK = ("wall_time_s", "real_time_factor", "timing")


def _sweep(args: argparse.Namespace, workers: int) -> tuple[float, list[dict[str, object]]]:
    plan = build_plan(
        args.skill, [parse_vary(v) for v in args.vary], parse_seeds(args.seeds), args.plant
    )
    with tempfile.TemporaryDirectory(prefix="tskill-bench-sweep-") as tmp:
        pool = LocalPool(workers)
        t0 = time.perf_counter()
        try:
            result = run_sweep(plan, pool, Path(tmp))
        finally:
            pool.close()
        wall = time.perf_counter() - t0
    physics = [
        {k: v for k, v in (r.summary or {}).items() if k not in WALL_CLOCK} for r in result.records
    ]
    return wall, physics


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--skill", type=Path, default=ROOT / "skills" / "press.yaml")
    p.add_argument(
        "--vary", action="append", default=None, help="as tskill sweep --vary (repeatable)"
    )
    p.add_argument("--seeds", default="2")
    p.add_argument("--plant", default="realistic")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--repeat", type=int, default=1, help="pairs of measurements")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    args.vary = args.vary or ["scene.stiffness_n_m=5000,10000,15000,20000"]
    times: dict[int, list[float]] = {1: [], args.workers: []}
    reference = None
    for i in range(args.repeat):
        order = (1, args.workers) if i % 2 == 0 else (args.workers, 1)
        for n in order:
            wall, physics = _sweep(args, n)
            times[n].append(wall)
            if reference is None:
                reference = physics
            assert physics == reference, "the runs differ between pools"
    one, many = statistics.median(times[1]), statistics.median(times[args.workers])
    runs = len(reference or [])
    out = {
        "skill": str(args.skill),
        "runs": runs,
        "workers": args.workers,
        "wall_s_1_worker": round(one, 2),
        f"wall_s_{args.workers}_workers": round(many, 2),
        "speedup": round(one / many, 3),
        "runs_per_minute_1_worker": round(60 * runs / one, 2),
        f"runs_per_minute_{args.workers}_workers": round(60 * runs / many, 2),
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(
            f"{runs} runs of {args.skill.name}: 1 worker {one:.1f} s, {args.workers} workers "
            f"{many:.1f} s: × {one / many:.2f}"
        )


if __name__ == "__main__":
    main()
