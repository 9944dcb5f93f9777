"""The Franka Emika Panda, loaded offline from example-robot-data's URDF into both models.

pinocchio is the controller's model, MuJoCo the plant. Both are built from the same URDF text,
cut at the flange (``panda_link8``: no hand, no fingers), with the skill's tool attached at the
flange in both: its mass, centre of mass and inertia, and a tool-tip frame (pinocchio frame
:data:`TIP_FRAME`, MuJoCo site of the same name). MuJoCo gets torque (motor) actuators limited to
the Panda's joint torques, the URDF's joint limits, and collision geoms that touch the world but
not each other.

The URDF ships in the PyPI package ``example-robot-data`` (version 6 has no Python module; the
file is found through ``importlib.metadata``). MuJoCo reads no COLLADA, so the ``.dae`` visuals
are dropped and ``package://`` paths made absolute before it parses the text.
"""

from __future__ import annotations

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import mujoco
import numpy as np
import pinocchio as pin

from ..compiled import ToolModel
from ..errors import TskillError
from ..geometry import quat_to_matrix
from ..panda_limits import CONTROL_PERIOD_S, TAU_MAX_NM

__all__ = [
    "FLANGE_FRAME",
    "JOINT_NAMES",
    "TIP_FRAME",
    "PinocchioPanda",
    "build_pinocchio",
    "mujoco_panda_spec",
    "panda_urdf_text",
]

JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))
FLANGE_FRAME = "panda_link8"
TIP_FRAME = "tool_tip"
_KEEP_LINKS = {f"panda_link{i}" for i in range(9)}
# Contact bits: robot geoms (arm and tool) touch the world's geoms but not each other.
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 2


def _share_dir() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise TskillError(
            "the Panda model needs the package example-robot-data (pip install example-robot-data)"
        ) from None
    return Path(str(dist.locate_file("cmeel.prefix/share")))


@functools.cache
def panda_urdf_text() -> str:
    """The Panda URDF cut at the flange, visuals dropped, mesh paths absolute (cached)."""
    share = _share_dir()
    path = share / "example-robot-data/robots/panda_description/urdf/panda.urdf"
    root = ET.fromstring(path.read_text(encoding="utf-8"))
    for link in list(root.findall("link")):
        if link.get("name") not in _KEEP_LINKS:
            root.remove(link)
            continue
        for visual in link.findall("visual"):
            link.remove(visual)
        for mesh in link.iter("mesh"):
            name = mesh.get("filename", "")
            if name.startswith("package://"):
                mesh.set("filename", str(share / name.removeprefix("package://")))
    for joint in list(root.findall("joint")):
        child = joint.find("child")
        if child is None or child.get("link") not in _KEEP_LINKS:
            root.remove(joint)
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, slots=True)
class PinocchioPanda:
    """The controller's model: pinocchio model and data, and the frames it uses."""

    model: Any  # pin.Model
    data: Any  # pin.Data
    tip_frame: int  # frame id of the tool tip
    flange_frame: int  # frame id of the flange
    tool: ToolModel


def _tool_key(tool: ToolModel) -> tuple[Any, ...]:
    return (
        tool.name,
        tuple(tool.tip_position),
        tuple(tool.tip_orientation),
        tool.mass,
        tuple(tool.center_of_mass),
        tuple(tool.inertia),
    )


def build_pinocchio(tool: ToolModel) -> PinocchioPanda:
    """A fresh pinocchio model of the Panda holding ``tool`` (the model is built once per tool
    and copied; each caller gets its own data)."""
    key = _tool_key(tool)
    if key not in _PIN_MODELS:
        if len(_PIN_MODELS) >= 8:
            _PIN_MODELS.pop(next(iter(_PIN_MODELS)))
        _PIN_MODELS[key] = _pinocchio_model(tool)
    model = pin.Model(_PIN_MODELS[key])
    return PinocchioPanda(
        model, model.createData(), model.getFrameId(TIP_FRAME), model.getFrameId(FLANGE_FRAME), tool
    )


_PIN_MODELS: dict[tuple[Any, ...], Any] = {}


def _pinocchio_model(tool: ToolModel) -> Any:
    model = pin.buildModelFromXML(panda_urdf_text())
    flange = model.getFrameId(FLANGE_FRAME)
    frame = model.frames[flange]
    joint = frame.parentJoint
    flange_in_joint = frame.placement
    inertia = pin.Inertia(tool.mass, np.asarray(tool.center_of_mass, float), np.diag(tool.inertia))
    model.appendBodyToJoint(joint, inertia, flange_in_joint)
    tip = pin.SE3(quat_to_matrix(tool.tip_orientation), np.asarray(tool.tip_position, float))
    model.addFrame(
        pin.Frame(TIP_FRAME, joint, flange, flange_in_joint * tip, pin.FrameType.OP_FRAME)
    )
    return model


def mujoco_panda_spec(
    tool: ToolModel,
    *,
    tip_radius: float = 0.004,
    shaft_radius: float = 0.012,
    tip_condim: int = 6,
    tip_shape: Literal["flat", "sphere", "blade"] = "flat",
    blade_half_length: float = 0.008,
    tip_friction: tuple[float, float, float] = (1.0, 0.005, 0.0001),
) -> mujoco.MjSpec:
    """The Panda holding ``tool`` as an :class:`mujoco.MjSpec`, ready for a scene to add to.

    The tool is a shaft from the flange towards the tip and a tip geom (``condim`` 6, so that
    torsional and rolling friction act there: a screwdriver turns a screw through it): a small
    cylinder whose flat end is the tip (a bit), a sphere centred on the tip (a hook's nose), or a
    capsule along the tip frame's x axis through the tip (a blade's edge). The tool's inertial
    properties are the skill's, not the geoms'.
    """
    spec = mujoco.MjSpec.from_string(panda_urdf_text())
    spec.compiler.fusestatic = False  # keep the flange and the tool as bodies of their own
    spec.option.timestep = CONTROL_PERIOD_S  # one physics step per control period
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    for geom in spec.geoms:
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
    flange = _flange_body(spec)
    body = flange.add_body(name="tool")
    body.explicitinertial = True
    body.mass = tool.mass
    body.ipos = np.asarray(tool.center_of_mass, float)
    body.inertia = np.maximum(np.asarray(tool.inertia, float), 1e-9)
    tip = np.asarray(tool.tip_position, float)
    axis_len = float(np.linalg.norm(tip))
    direction = tip / axis_len if axis_len > 1e-9 else np.array([0.0, 0.0, 1.0])
    tip_half = 0.002
    if axis_len > 4 * tip_half + 0.02:
        shaft = body.add_geom(name="tool_shaft", type=mujoco.mjtGeom.mjGEOM_CAPSULE)
        shaft.fromto = np.concatenate(
            (0.01 * direction, tip - (0.01 + 2 * tip_half + shaft_radius) * direction)
        )
        shaft.size = [shaft_radius, 0, 0]
    if tip_shape == "flat":
        end = body.add_geom(name="tool_tip_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER)
        end.fromto = np.concatenate((tip - 2 * tip_half * direction, tip))
    elif tip_shape == "sphere":
        end = body.add_geom(name="tool_tip_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE)
        end.pos = tip
    else:
        edge = quat_to_matrix(np.asarray(tool.tip_orientation, float))[:, 0] * blade_half_length
        end = body.add_geom(name="tool_tip_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE)
        end.fromto = np.concatenate((tip - edge, tip + edge))
    end.size = [tip_radius, 0, 0]
    end.condim = tip_condim
    end.friction = list(tip_friction)
    end.priority = 1  # the tip's friction applies in its contacts (the scene scales it)
    for geom in (g for g in spec.geoms if g.name.startswith("tool")):
        geom.contype, geom.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
        geom.density = 0.0
    site = body.add_site(name=TIP_FRAME)
    site.pos = tip
    site.quat = np.asarray(tool.tip_orientation, float)
    for name, tau in zip(JOINT_NAMES, TAU_MAX_NM, strict=True):
        act = spec.add_actuator(name=f"{name}_motor", target=name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.gainprm[0] = 1.0
        act.ctrllimited = True
        act.ctrlrange = [-tau, tau]
    return spec


def _flange_body(spec: mujoco.MjSpec) -> Any:
    flange = spec.body(FLANGE_FRAME)
    if flange is None:
        raise TskillError(f"the Panda URDF has no body {FLANGE_FRAME} after loading into MuJoCo")
    return flange
