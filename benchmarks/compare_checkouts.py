"""Two checkouts side by side: the same runs' summaries and recordings, and `tskill bench`.

A restructuring must leave behaviour alone; this script is how that is checked. It makes a
detached git worktree of ``--base`` (default ``HEAD``), runs in one invocation, with the same
Python, every shipped skill (``tskill run --json``) and every shipped operator (``tskill
record --json``) in the base and in this working tree, and compares:

- the summaries key by key (the wall-clock fields ``wall_time_s``, ``real_time_factor`` and
  ``timing`` aside; ``--ignore KEY`` drops more, e.g. the keys a command's own summary keeps);
- the recordings' headers and columns: the largest absolute difference per column, and the row
  counts.

``--bench N`` also times `tskill bench --json` N times in each checkout, interleaved (base, new,
base, new, ...), and prints the medians of the ratios and their relative change.

Usage::

    .venv/bin/python benchmarks/compare_checkouts.py --base a0c688b [--bench 5] [--only run]

The base checkout runs from source (its ``cli/`` linked in as ``tactile_dsl/cli``), so no
second install is needed. Exit 0 when every summary is equal and every recording identical, 1
otherwise (the differences are printed).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SKILLS = ["unscrew", "lever", "lever_inclined", "cut"]
OPERATORS = ["unscrew", "lever", "cut"]
WALL_CLOCK = {"wall_time_s", "real_time_factor", "timing"}
RATIOS = ("control_to_mj_step_ratio", "closed_loop_to_mj_step_ratio")


def _tskill(
    checkout: Path, args: list[str], env: dict[str, str]
) -> subprocess.CompletedProcess[str]:
    """``tskill ARGS`` with ``checkout``'s package first on the path."""
    # the entry point: tactile_dsl.cli.main, or tactile_dsl.cli.app.main in older trees; the
    # editable install's import hook (scikit-build-core's, ahead of sys.path) is dropped for
    # another checkout, whose sources then come from PYTHONPATH (older trees have no compiled
    # part; a newer base would need its own install)
    unhook = (
        "sys.meta_path[:] = [f for f in sys.meta_path "
        "if type(f).__name__ != 'ScikitBuildRedirectingFinder']; "
        if checkout.resolve() != ROOT
        else ""
    )
    code = (
        f"import sys, importlib; {unhook}import tactile_dsl.cli as c; sys.argv[0] = 'tskill'; "
        "m = getattr(c, 'main', None) or importlib.import_module('tactile_dsl.cli.app').main; m()"
    )
    env = {**env, "PYTHONPATH": str(checkout)}
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=checkout,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )


def _read_recording(path: Path) -> tuple[dict[str, Any], np.ndarray]:
    """A recording of either checkout, read by this one's reader (which reads every format)."""
    from tactile_dsl.recording_reader import read_recording

    rec = read_recording(path)
    return rec.header, rec.data


def _diff_dicts(
    a: Any, b: Any, path: str, ignore: set[str], out: list[str], rtol: float = 0.0
) -> None:
    """What differs between ``a`` and ``b``: numbers beyond ``rtol`` of the larger one (0:
    exactly equal), everything else exactly."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in ignore:
                continue
            if k not in a or k not in b:
                out.append(f"{path}{k}: only in {'new' if k in b else 'base'}")
                continue
            _diff_dicts(a[k], b[k], f"{path}{k}.", ignore, out, rtol)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _diff_dicts(x, y, f"{path}{i}.", ignore, out, rtol)
    elif (
        rtol > 0.0
        and isinstance(a, int | float)
        and isinstance(b, int | float)
        and not isinstance(a, bool)
        and not isinstance(b, bool)
    ):
        if abs(a - b) > rtol * max(abs(a), abs(b)):
            out.append(f"{path.rstrip('.')}: base {a!r} new {b!r}")
    elif a != b:
        out.append(f"{path.rstrip('.')}: base {a!r} new {b!r}")


def _compare_recordings(base: Path, new: Path, out: list[str]) -> dict[str, float]:
    hb, db = _read_recording(base)
    hn, dn = _read_recording(new)
    if hb["columns"] != hn["columns"]:
        out.append(f"recording columns differ: {hb['columns']} / {hn['columns']}")
        return {}
    # the format and its storage types may differ: the rows are compared, as read
    _diff_dicts(hb, hn, "header.", {"skill_file", "operator", "format", "storage"}, out)
    if len(db) != len(dn):
        out.append(f"recording rows: base {len(db)} new {len(dn)}")
    n = min(len(db), len(dn))
    diffs = {}
    for i, c in enumerate(hb["columns"]):
        d = float(np.max(np.abs(db[:n, i] - dn[:n, i]))) if n else 0.0
        if d > 0.0:
            diffs[c] = d
    return diffs


def _behaviour(base: Path, only: str, ignore: set[str], rtol: float = 0.0) -> bool:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    jobs: list[tuple[str, list[str]]] = []
    if only in ("all", "run"):
        jobs += [(f"run {s}", ["run", f"skills/{s}.yaml", "--json"]) for s in SKILLS]
    if only in ("all", "record"):
        jobs += [
            (f"record {o}", ["record", "--scene", o, "--operator", f"demos/{o}.operator.yaml"])
            for o in OPERATORS
        ]
    same = True
    with tempfile.TemporaryDirectory() as tmp:
        for label, args in jobs:
            results = {}
            for side, checkout in (("base", base), ("new", ROOT)):
                out_dir = Path(tmp) / side / label.replace(" ", "_")
                extra = ["--out", str(out_dir)] + (["--json"] if args[0] == "record" else [])
                p = _tskill(checkout, [*args, *extra], env)
                if p.returncode not in (0, 3):
                    print(f"{label} ({side}): exit {p.returncode}\n{p.stderr[-3000:]}")
                    return False
                results[side] = (json.loads(p.stdout), out_dir)
            problems: list[str] = []
            _diff_dicts(
                results["base"][0], results["new"][0], "", WALL_CLOCK | ignore, problems, rtol
            )
            diffs = _compare_recordings(
                results["base"][1] / "recording.tsrec",
                results["new"][1] / "recording.tsrec",
                problems,
            )
            s = results["new"][0]
            what = s.get("reason") or ("success" if s.get("success") else "")
            equal = "summary equal" + (f" to {rtol:g}" if rtol > 0.0 else "")
            print(f"{label}: {equal if not problems else 'DIFFERENT'} ({what})")
            rtf = [results[side][0].get("real_time_factor") for side in ("base", "new")]
            if None not in rtf:
                print(f"    real-time factor: base {rtf[0]} new {rtf[1]} (× {rtf[1] / rtf[0]:.2f})")
            for line in problems:
                print(f"    {line}")
            if diffs:
                worst = sorted(diffs.items(), key=lambda kv: -kv[1])[:8]
                print(
                    "    recording columns differ (max |Δ|): "
                    + ", ".join(f"{c} {d:.3g}" for c, d in worst)
                )
            else:
                print("    recording identical")
            # with a tolerance the recordings' differences are reported, the summaries decide
            same = same and not problems and (rtol > 0.0 or not diffs)
    return same


def _bench(base: Path, repeats: int) -> None:
    env = dict(os.environ)
    figures: dict[str, dict[str, list[float]]] = {"base": {}, "new": {}}
    for _ in range(repeats):
        for side, checkout in (("base", base), ("new", ROOT)):
            p = _tskill(checkout, ["bench", "--json"], env)
            if p.returncode != 0:
                print(f"bench ({side}) failed:\n{p.stderr[-2000:]}")
                return
            result = json.loads(p.stdout)
            for k in RATIOS:
                figures[side].setdefault(k, []).append(float(result[k]))
    for k in RATIOS:
        b = statistics.median(figures["base"][k])
        n = statistics.median(figures["new"][k])
        print(
            f"{k}: base {b:.3f} new {n:.3f} ({(n / b - 1) * 100:+.1f} %); "
            f"base runs {figures['base'][k]}, new runs {figures['new'][k]}"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="HEAD", help="git revision to compare against")
    ap.add_argument("--only", choices=("all", "run", "record", "none"), default="all")
    ap.add_argument("--ignore", action="append", default=[], help="summary key to leave out")
    ap.add_argument(
        "--rtol",
        type=float,
        default=0.0,
        help="numbers in the summaries equal to this relative tolerance (default: exactly)",
    )
    ap.add_argument("--bench", type=int, default=0, metavar="N", help="time tskill bench N times")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base), args.base],
            check=True,
        )
        try:
            link = base / "tactile_dsl" / "cli"
            if not link.exists():
                link.symlink_to(base / "cli")
            same = (
                True
                if args.only == "none"
                else _behaviour(base, args.only, set(args.ignore), args.rtol)
            )
            if args.bench:
                _bench(base, args.bench)
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False
            )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
