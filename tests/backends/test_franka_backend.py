"""The Franka backend: the contract through the pylibfranka stand-in (its full read/write loop
against the MuJoCo Panda), the stand-in against the installed pylibfranka's names and signatures,
and the clear errors of a missing robot and of a reflex."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pylibfranka
import pytest

from tactile_dsl.backends import franka_standin
from tactile_dsl.backends.base import Backend, BackendError
from tactile_dsl.backends.franka_backend import FrankaBackend, collision_thresholds
from tactile_dsl.compiler import load_skill
from tactile_dsl.robot.dynamics import PinocchioDynamics
from tactile_dsl.robot.panda import build_pinocchio
from tactile_dsl.sim.scenes import build_scene

from ..conftest import ROOT
from .contract import BackendContract

SKILL = load_skill(ROOT / "skills" / "unscrew.yaml")


def _standin_backend(address: str = "sim-panda", **kw: object) -> FrankaBackend:
    scene = build_scene("unscrew", SKILL.tool)
    franka_standin.serve(address, scene, build_pinocchio(SKILL.tool))
    return FrankaBackend(address, SKILL.tool, franka=franka_standin, **kw)  # type: ignore[arg-type]


class TestFrankaBackendThroughTheStandIn(BackendContract):
    tool = SKILL.tool

    def make_backend(self) -> Backend:
        return _standin_backend()

    def test_it_leaves_gravity_to_the_robot(self, backend: Backend) -> None:
        assert backend.compensates_gravity
        np.testing.assert_array_equal(backend.hold_torque(), np.zeros(7))


def _split_top(text: str) -> list[str]:
    """Split on the commas outside brackets and quotes."""
    parts, depth, quote, cur = [], 0, "", []
    for ch in text:
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    if "".join(cur).strip():
        parts.append("".join(cur))
    return parts


def _params(doc: str) -> list[list[str]]:
    """Parameter names of each overload in a pybind11 docstring, without self."""
    out = []
    for line in doc.splitlines():
        m = re.match(r"^(?:\d+\. )?\w+\((.*)\) -> ", line.strip())
        if not m:
            continue
        names = [p.split(":")[0].split("=")[0].strip() for p in _split_top(m.group(1))]
        out.append([n for n in names if n and n not in ("self", "*args", "**kwargs")])
    return out


@pytest.mark.parametrize(
    "cls", ["Robot", "ActiveControlBase", "Model", "Torques", "Duration", "RealtimeConfig"]
)
def test_the_standin_matches_the_installed_pylibfranka(cls: str) -> None:
    real, ours = getattr(pylibfranka, cls), getattr(franka_standin, cls)
    public = [n for n in vars(ours) if not n.startswith("_") or n == "__init__"]
    for name in public:
        assert hasattr(real, name), f"pylibfranka.{cls} has no {name}"
        fn = getattr(ours, name)
        if not callable(fn) or isinstance(fn, franka_standin.RealtimeConfig):
            continue
        overloads = _params(getattr(real, name).__doc__ or "")
        if not overloads:
            continue
        sig = inspect.signature(fn)
        mine = [p for p in sig.parameters if p != "self"]
        variadic = any(p.kind is p.VAR_POSITIONAL for p in sig.parameters.values())
        assert variadic or mine in overloads, f"{cls}.{name}{tuple(mine)} vs {overloads}"
    # and the other way round: what the backend calls exists in both
    for name in {
        "Robot": ["start_torque_control", "set_collision_behavior", "set_load", "stop"],
        "ActiveControlBase": ["readOnce", "writeOnce"],
        "Torques": ["motion_finished", "tau_J"] if cls == "Torques" else [],
    }.get(cls, []):
        assert (hasattr(real, name) and hasattr(ours, name)) or name in vars(ours(np.zeros(7)))


def test_the_state_objects_carry_robotstate_field_names() -> None:
    fields = set(vars(franka_standin.RobotState()))
    real = {n for n in dir(pylibfranka.RobotState) if not n.startswith("_")}
    assert fields <= real, fields - real
    assert {"q", "dq", "tau_J", "O_T_EE", "O_F_ext_hat_K"} <= fields


def test_no_robot_at_the_address_is_a_clear_error() -> None:
    backend = FrankaBackend("192.0.2.1", SKILL.tool)  # the real pylibfranka, TEST-NET address
    with pytest.raises(
        BackendError,
        match=r"cannot connect to the robot at 192\.0\.2\.1: "
        r"NetworkException: libfranka",
    ):
        backend.start()


def test_a_torque_step_is_a_reflex_that_stops_cleanly() -> None:
    backend = _standin_backend("sim-panda-2")
    backend.start()
    backend.write(np.zeros(7))
    backend.read()
    step = np.zeros(7)
    step[3] = 5.0  # 5 Nm in one 1 ms cycle: 5000 Nm/s
    with pytest.raises(BackendError, match="controller_torque_discontinuity"):
        backend.write(step)
    with pytest.raises(BackendError, match="not running"):
        backend.read()
    backend.stop()


def test_collision_thresholds_sit_above_the_skill_force_limit() -> None:
    _, hi_t, _, hi_f = collision_thresholds(40.0, 60.0)
    assert hi_f[:3] == [60.0] * 3 and hi_t == [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]
    with pytest.raises(BackendError, match="must sit below"):
        collision_thresholds(30.0, 25.0)


def test_libfranka_dynamics_through_the_standin_equal_pinocchio_s() -> None:
    """On request the controller takes the robot's own model: column-major M and J read into
    views, C q̇ without gravity, the tip's pose from O_T_EE, all at the state read last."""
    assert _standin_backend("sim-model-0").dynamics() is None  # pinocchio's unless asked
    backend = _standin_backend("sim-model", dynamics="libfranka")
    state = backend.connect()
    dyn = backend.dynamics()
    assert dyn is not None and dyn.name == "libfranka" and not dyn.includes_gravity
    assert backend.describe()["dynamics"] == "libfranka"
    ref = PinocchioDynamics(build_pinocchio(SKILL.tool), includes_gravity=False)
    arrays = (dyn.M, dyn.bias, dyn.J, dyn.x, dyn.R)
    state = backend.start()
    tau = np.zeros(7)
    for k in range(300):  # a slow push on joints 1, 4 and 7: the arm moves
        tau[[0, 3, 6]] = min(k, 100) * 0.005
        dyn.update(state.q, state.dq)
        ref.update(state.q, state.dq)
        np.testing.assert_allclose(dyn.M, ref.M, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dyn.J, ref.J, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dyn.bias, ref.bias, rtol=0, atol=1e-9)
        np.testing.assert_allclose(dyn.x, ref.x, rtol=0, atol=1e-6)
        np.testing.assert_allclose(dyn.R, ref.R, rtol=0, atol=1e-6)
        backend.write(tau)
        state = backend.read()
    assert float(np.abs(state.dq).max()) > 0.05  # it moved, and the bias was not zero
    assert float(np.abs(dyn.bias).max()) > 1e-4
    assert all(a is b for a, b in zip(arrays, (dyn.M, dyn.bias, dyn.J, dyn.x, dyn.R), strict=True))
    backend.stop()
