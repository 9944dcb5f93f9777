"""Our control step against robosuite's OSC update, side by side on one machine (issue 17, item 5).

robosuite (1.5.2) needs MuJoCo 3 (its Panda does not load in MuJoCo 4), so it lives in its own
virtual environment, made once:

    python3 -m venv .venv-robosuite
    .venv-robosuite/bin/pip install robosuite==1.5.2 mujoco==3.3.7

and this script, run with tskill's Python, starts ``peer_osc_worker.py`` there and alternates
batches in one invocation: ``--steps`` of our control step (the policy look-up and the
force/impedance law at the frozen state of ``tskill bench``'s press, pinocchio's model passes
included), then as many of robosuite's OSC updates (``run_controller()``, its reads of M and J
from MuJoCo included), ``--repeats`` times. It prints the medians, the machine and the ratio
(theirs / ours). Both sides' processes share the machine: the batches alternate so that both
see the same load.

    .venv/bin/python benchmarks/peer_osc.py [--peer-python .venv-robosuite/bin/python]
        [--repeats 9] [--steps 5000] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def _ours() -> Any:
    """A callable running one control step at the bench's settled press (its frozen state)."""
    from tactile_dsl.bench import settled_press

    press = settled_press()
    policy, ctl, inp = press.policy, press.ctl, press.inp

    def step() -> None:
        policy.command(1.0, ctl.state.R, True, inp)
        ctl.step(inp)

    return step


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--peer-python", default=str(ROOT / ".venv-robosuite" / "bin" / "python"))
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if not Path(args.peer_python).exists():
        print(f"{args.peer_python}: no robosuite environment there (see the docstring)")
        return 2
    sys.path.insert(0, str(ROOT))
    from tactile_dsl.machine import this_machine

    worker = subprocess.Popen(
        [args.peer_python, str(ROOT / "benchmarks" / "peer_osc_worker.py")],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert worker.stdin is not None
    assert worker.stdout is not None

    def answer(prefix: str) -> str:
        assert worker.stdout is not None
        for line in worker.stdout:
            if line.startswith(prefix):
                return line[len(prefix) :].strip()
        raise SystemExit(f"the robosuite worker ended (exit {worker.wait()})")

    peer = answer("ready ")
    step = _ours()
    ours: list[float] = []
    theirs: list[float] = []
    perf = time.perf_counter_ns
    try:
        for _ in range(2):  # warm-up, both sides
            for _ in range(1000):
                step()
            worker.stdin.write("1000\n")
            worker.stdin.flush()
            answer("osc ")
        for _ in range(args.repeats):
            gc.disable()
            start = perf()
            for _ in range(args.steps):
                step()
            ours.append((perf() - start) / args.steps / 1e3)
            gc.enable()
            worker.stdin.write(f"{args.steps}\n")
            worker.stdin.flush()
            theirs.append(float(answer("osc ")))
    finally:
        worker.stdin.close()
        worker.wait()
    o, t = statistics.median(ours), statistics.median(theirs)
    machine = this_machine()
    result = {
        "ours_control_step_us": round(o, 3),
        "robosuite_osc_update_us": round(t, 3),
        "ratio_osc_to_ours": round(t / o, 2),
        "repeats": args.repeats,
        "steps_per_repeat": args.steps,
        "peer": peer,
        "machine": dataclasses.asdict(machine),
        "ours_runs_us": [round(v, 3) for v in ours],
        "robosuite_runs_us": [round(v, 3) for v in theirs],
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"machine: {machine.describe()}")
        print(f"peer: {peer}")
        print(f"our control step (policy look-up + law, model passes included): {o:8.2f} µs")
        print(f"robosuite OSC update (run_controller, M and J read included):  {t:8.2f} µs")
        print(f"ratio (robosuite / ours): {t / o:.1f}   medians of {args.repeats} × {args.steps}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
