"""The Franka backend: the contract through the pylibfranka stand-in (its full read/write loop
against the MuJoCo Panda), the stand-in against the installed pylibfranka's names and signatures,
and the clear errors of a missing robot and of a reflex."""

from __future__ import annotations

import collections.abc
import inspect
import re
import typing

import numpy as np
import pylibfranka
import pytest

from tactile_dsl.backends import franka_standin
from tactile_dsl.backends.base import Backend, BackendError
from tactile_dsl.backends.franka_backend import FrankaBackend, collision_thresholds
from tactile_dsl.language.compiler import load_skill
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


_FIXED = re.compile(r'^typing\.Annotated\[(.*), "FixedSize\((\d+)\)"\]$')


def _doc_type(text: str) -> str:
    """A pybind11 docstring's type, canonical: classes by name, float sequences (in or out)
    as floats[N]."""
    t = re.sub(r"pylibfranka\._pylibfranka\.|franka::", "", text.strip())
    if m := _FIXED.match(t):
        return f"{_doc_type(m.group(1))}[{m.group(2)}]"
    if t in (
        "collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex]",
        "list[float]",
    ):
        return "floats"
    if t == "typing.SupportsFloat | typing.SupportsIndex":
        return "float"
    if t.startswith("tuple[") and t.endswith("]"):
        return "tuple[" + ", ".join(_doc_type(p) for p in _split_top(t[6:-1])) + "]"
    return t


def _hint_type(hint: object) -> str:
    """The same canonical form of one of our annotations."""
    if typing.get_origin(hint) is typing.Annotated:
        base, *meta = typing.get_args(hint)
        (size,) = (re.fullmatch(r"FixedSize\((\d+)\)", str(m)) for m in meta)
        assert size is not None
        return f"{_hint_type(base)}[{size.group(1)}]"
    origin = typing.get_origin(hint)
    if origin in (collections.abc.Sequence, list) and typing.get_args(hint) == (float,):
        return "floats"
    if origin is tuple:
        return "tuple[" + ", ".join(_hint_type(a) for a in typing.get_args(hint)) + "]"
    if hint is type(None):
        return "None"
    return getattr(hint, "__name__", str(hint))


def _overloads(doc: str) -> list[tuple[list[tuple[str, str]], str]]:
    """Each overload of a pybind11 docstring: its (name, type) parameters without self, and
    its return type, canonical."""
    out = []
    for line in doc.splitlines():
        m = re.match(r"^(?:\d+\. )?\w+\((.*)\) -> (.*)$", line.strip())
        if not m:
            continue
        params = []
        for p in _split_top(m.group(1)):
            name, _, rest = p.partition(":")
            name = name.split("=")[0].strip()
            if not name or name in ("self", "*args", "**kwargs"):
                continue
            params.append((name, _doc_type(rest.split(" = ")[0])))
        out.append((params, _doc_type(m.group(2))))
    return out


@pytest.mark.parametrize(
    "cls", ["Robot", "ActiveControlBase", "Model", "Torques", "Duration", "RealtimeConfig"]
)
def test_the_standin_matches_the_installed_pylibfranka(cls: str) -> None:
    """Names, parameter names and types (sizes of float sequences included) and return types
    of every method the stand-in has, against the installed bindings' own signatures."""
    real, ours = getattr(pylibfranka, cls), getattr(franka_standin, cls)
    public = [n for n in vars(ours) if not n.startswith("_") or n == "__init__"]
    for name in public:
        assert hasattr(real, name), f"pylibfranka.{cls} has no {name}"
        fn = getattr(ours, name)
        if not callable(fn) or isinstance(fn, franka_standin.RealtimeConfig):
            continue
        overloads = _overloads(getattr(real, name).__doc__ or "")
        if not overloads:
            continue  # (no Python signature: e.g. classes the bindings build themselves)
        sig = inspect.signature(fn)
        hints = typing.get_type_hints(fn, include_extras=True)
        mine = [(p, _hint_type(hints[p])) for p in sig.parameters if p != "self"]
        ret = _hint_type(hints["return"])
        if any(p.kind is p.VAR_POSITIONAL for p in sig.parameters.values()):
            assert all(r == ret for _, r in overloads), f"{cls}.{name} -> {ret} vs {overloads}"
            continue
        assert (mine, ret) in overloads, f"{cls}.{name}{mine} -> {ret}, real: {overloads}"
    # and the other way round: what the backend calls exists in both
    for name in {
        "Robot": ["start_torque_control", "set_collision_behavior", "set_load", "stop"],
        "ActiveControlBase": ["readOnce", "writeOnce"],
        "Torques": ["motion_finished", "tau_J"] if cls == "Torques" else [],
    }.get(cls, []):
        assert (hasattr(real, name) and hasattr(ours, name)) or name in vars(ours(np.zeros(7)))


def test_the_signature_comparison_sees_a_changed_type_or_size() -> None:
    doc = (
        "set_EE(self: pylibfranka._pylibfranka.Robot, arg0: typing.Annotated["
        "collections.abc.Sequence[typing.SupportsFloat | typing.SupportsIndex], "
        '"FixedSize(16)"]) -> None'
    )
    ((params, ret),) = _overloads(doc)
    hints = typing.get_type_hints(franka_standin.Robot.set_EE, include_extras=True)
    assert params == [("arg0", _hint_type(hints["arg0"]))] == [("arg0", "floats[16]")]
    assert ret == "None"
    assert _doc_type(doc.split("arg0: ")[1].split(") ->")[0].replace("16", "12")) == "floats[12]"
    assert _hint_type(franka_standin.In7) != _hint_type(franka_standin.Out42)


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


def test_the_arm_must_start_where_the_preflight_started_it() -> None:
    """A goal-mode P1 moves faster the farther it has to go, and the joints' margins were
    checked from the preflight's start: an arm elsewhere is refused before anything moves."""
    import mujoco

    scene = build_scene("unscrew", SKILL.tool)
    start = scene.start_q.copy()
    scene.data.qpos[0] += 0.4  # joint 1 turned away by 0.4 rad
    mujoco.mj_forward(scene.model, scene.data)
    franka_standin.serve("sim-start", scene, build_pinocchio(SKILL.tool))
    backend = FrankaBackend(
        "sim-start",
        SKILL.tool,
        franka=franka_standin,  # type: ignore[arg-type]
        start_q=start,
    )
    stops: list[object] = []
    real_stop = franka_standin.Robot.stop

    def stop(self: franka_standin.Robot) -> None:
        stops.append(self)
        real_stop(self)

    franka_standin.Robot.stop = stop  # type: ignore[method-assign]
    try:
        with pytest.raises(
            BackendError, match=r"joint 1 is 0\.400 rad off.*move it to q = \["
        ) as e:
            backend.connect()
    finally:
        franka_standin.Robot.stop = real_stop  # type: ignore[method-assign]
    assert "nothing was moved" in str(e.value)
    assert stops and backend._robot is None  # the robot stopped, the connection dropped
    np.testing.assert_allclose(scene.data.qpos[0], start[0] + 0.4)
    scene.data.qpos[0] -= 0.38  # 0.02 rad off (the tip ~10 mm): within tolerance
    mujoco.mj_forward(scene.model, scene.data)
    backend = FrankaBackend("sim-start", SKILL.tool, franka=franka_standin, start_q=start)  # type: ignore[arg-type]
    backend.connect()
    backend.stop()


def test_the_robots_own_model_must_agree_with_the_preflights(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    backend = _standin_backend("sim-agree", dynamics="libfranka")
    backend.connect()
    agreement = backend.describe()["model_agreement"]
    assert agreement["mass_rel"] < 1e-9 and agreement["jacobian_max"] < 1e-9
    backend.stop()
    real_mass = franka_standin.Model.mass
    monkeypatch.setattr(
        franka_standin.Model, "mass", lambda self, arg0: [1.5 * v for v in real_mass(self, arg0)]
    )
    backend = _standin_backend("sim-disagree", dynamics="libfranka")
    with pytest.raises(BackendError, match=r"mass matrix by 50%.*--dynamics pinocchio"):
        backend.connect()
    # the robot's model without the tool's load: it shows in the wrist's entries only
    import dataclasses

    import pinocchio as pin

    bare = build_pinocchio(dataclasses.replace(SKILL.tool, mass=1e-6, inertia=(1e-9,) * 3))

    def unloaded(self: franka_standin.Model, arg0: franka_standin.RobotState) -> list[float]:
        m = pin.crba(bare.model, bare.data, np.asarray(arg0.q, float))
        return [float(v) for v in np.asarray(m).reshape(-1, order="F")]

    monkeypatch.setattr(franka_standin.Model, "mass", unloaded)
    backend = _standin_backend("sim-unloaded", dynamics="libfranka")
    with pytest.raises(BackendError, match=r"mass matrix by \d+% of √\(M_ii M_jj\)"):
        backend.connect()
