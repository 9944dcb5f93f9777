"""robosuite's side of ``peer_osc.py``; runs in robosuite's own environment (it pins an older
MuJoCo than tskill's), driven over stdin/stdout.

It builds robosuite's ``Lift`` task with its Panda and the default arm controller, the
operational space controller (OSC_POSE), steps the environment once so that a goal is set,
then answers each line ``N`` on stdin with the mean time of N OSC updates [µs] on one line
``osc <µs>``: per update the controller's state is marked stale (``new_update``), as the
environment does every simulation step, and ``run_controller()`` reads J, M and the site's
pose from MuJoCo (``mj_fullM``, the site Jacobians), computes the OSC torques and clips them.
``lite_physics`` is robosuite's default (True): the update runs no ``mj_forward`` of its own,
as our control step runs no physics. The first line it prints is ``ready <versions>``.
"""

from __future__ import annotations

import gc
import os
import sys
import time


def main() -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    import numpy as np
    import robosuite as suite
    from robosuite.controllers import load_composite_controller_config

    config = load_composite_controller_config(controller="BASIC", robot="Panda")
    env = suite.make(
        "Lift",
        robots="Panda",
        controller_configs=config,
        has_renderer=False,
        has_offscreen_renderer=False,
        use_camera_obs=False,
        control_freq=20,
    )
    env.reset()
    env.step(np.zeros(env.action_dim))  # a goal set, the arm under OSC
    arm = env.robots[0].part_controllers["right"]
    kind = type(arm).__name__
    out = sys.stdout
    out.write(
        f"ready robosuite {suite.__version__} mujoco {mujoco.__version__} numpy "
        f"{np.__version__} {kind} lite_physics={arm.lite_physics}\n"
    )
    out.flush()
    perf = time.perf_counter_ns
    for line in sys.stdin:
        n = int(line)
        gc.disable()
        start = perf()
        for _ in range(n):
            arm.new_update = True
            arm.run_controller()
        elapsed = perf() - start
        gc.enable()
        out.write(f"osc {elapsed / n / 1e3:.4f}\n")
        out.flush()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
