"""The plant: how far the simulated robot is from the ideal one the controller assumes.

A :class:`Plant` is a named set of knobs (:data:`PLANT_KNOBS`), each a number in SI units with
what it models and where its value comes from. ``ideal`` sets every knob to 0: the wrench is
MuJoCo's exact contact wrench, the task frame is reported where it is. ``realistic`` gives the
Panda's imperfections their published magnitudes. A run names its plant (``--plant``, or the
skill's ``simulation: {plant: NAME}``) and changes single knobs with ``--set plant.NAME=V``; the
run's seed (``--seed``) draws every random part of it (the wrench's bias direction and noise,
the perception error), so that a run is reproducible from its plant, knobs and seed.

The knobs act on what the robot reports, in
:class:`~tactile_dsl.sim.wrench_estimate.WrenchEstimate` (the external wrench estimate) and in
the perceived task frame (:func:`perceived_pose`), and on the plant's physics: the torque
command's delay (the MuJoCo backend's), the arm's joint friction (Gaz et al.'s identified
model, applied as a joint torque of the velocity) and its masses (:func:`mass_errors`: the
simulated links and tool differ from the model the controller computes with, which stays the
skill's).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .compiled import FloatArray
from .errors import TskillError, did_you_mean
from .geometry import quat_exp, quat_mul

__all__ = [
    "PANDA_COULOMB_FRICTION_NM",
    "PANDA_FRICTION_PHI1",
    "PANDA_FRICTION_PHI2",
    "PANDA_FRICTION_PHI3",
    "PLANTS",
    "PLANT_KNOBS",
    "MassErrors",
    "Plant",
    "PlantKnob",
    "mass_errors",
    "perceived_pose",
    "plant_named",
    "random_direction",
]


@dataclass(frozen=True)
class PlantKnob:
    """One imperfection: its name, unit, what it models, the realistic value and its source,
    and the range a value may take."""

    name: str
    unit: str
    models: str
    realistic: float
    source: str
    low: float = 0.0
    high: float = math.inf

    def check(self, value: float) -> str | None:
        """Why ``value`` is not allowed for this knob, or None."""
        if self.low <= value <= self.high:
            return None
        return f"{self.models} must lie in [{self.low:g}, {self.high:g}] {self.unit}"


PLANT_KNOBS: tuple[PlantKnob, ...] = (
    PlantKnob(
        "wrench_noise_n",
        "N",
        "standard deviation of the white noise on each force component of the reported wrench",
        0.15,
        "Panda datasheet: force repeatability 0.15 N (noise at rest 0.035 N RMS; in motion the "
        "estimate also carries friction and model errors)",
        high=10.0,
    ),
    PlantKnob(
        "wrench_noise_nm",
        "Nm",
        "standard deviation of the white noise on each moment component",
        0.05,
        "Panda datasheet: torque repeatability 0.05 Nm (noise at rest 0.005 Nm RMS)",
        high=1.0,
    ),
    PlantKnob(
        "wrench_bias_n",
        "N",
        "magnitude of a constant force bias, in a direction drawn from the seed",
        1.0,
        "Panda datasheet: relative force accuracy 0.8 N; at rest without a tool 1.4-2.2 N "
        "offsets that change with the configuration (franka_ros issue 404)",
        high=20.0,
    ),
    PlantKnob(
        "wrench_bias_nm",
        "Nm",
        "magnitude of a constant moment bias, in a direction drawn from the seed",
        0.15,
        "Panda datasheet: relative torque accuracy 0.15 Nm",
        high=2.0,
    ),
    PlantKnob(
        "wrench_cutoff_hz",
        "Hz",
        "cut-off of the first-order low-pass the estimate has been through (0: none)",
        100.0,
        "not published (libfranka: O_F_ext_hat_K is computed in the robot's controller); "
        "assumed of the order of libfranka's own filters' default, 100 Hz",
        high=500.0,
    ),
    PlantKnob(
        "wrench_delay_cycles",
        "cycles",
        "control cycles by which the reported wrench lags the contact (whole cycles)",
        1.0,
        "libfranka: a command is seen in the state of the next sample (1 ms)",
        high=10.0,
    ),
    PlantKnob(
        "command_delay_cycles",
        "cycles",
        "control cycles by which a torque command reaches the joints after it is sent "
        "(whole cycles)",
        1.0,
        "libfranka: a command is applied with the next sample (1 ms)",
        high=10.0,
    ),
    PlantKnob(
        "joint_friction_scale",
        "-",
        "friction in the arm's seven joints, which the controller does not know, as a multiple "
        "of the Panda's identified friction (a sigmoid of the joint velocity)",
        1.0,
        "Gaz et al., IEEE RA-L 4(4) 2019: each joint's identified sigmoid, saturating at "
        "0.15-0.64 Nm (φ1/2) above a few tenths of a rad/s",
        high=5.0,
    ),
    PlantKnob(
        "link_mass_error",
        "-",
        "fraction by which each arm link's mass (its inertia with it) differs from the "
        "controller's model, up or down as the seed draws for each link",
        0.05,
        "assumed: the model is Gaz et al. 2019's identification, whose fit leaves errors of a "
        "few percent; 5 % makes a gravity torque error of the size of the 1.4-2.2 N offsets "
        "seen at rest (franka_ros issue 404)",
        high=0.5,
    ),
    PlantKnob(
        "tool_mass_error",
        "-",
        "fraction by which the tool's mass differs from the skill's tool.mass, up or down as "
        "the seed draws",
        0.1,
        "assumed: a tool weighed by hand and entered as the robot's load (Franka's load "
        "parameters are the user's own numbers)",
        high=0.5,
    ),
    PlantKnob(
        "tool_com_error_m",
        "m",
        "distance by which the tool's centre of mass is off the skill's tool.center_of_mass, in "
        "a direction drawn from the seed",
        0.01,
        "assumed: a centre of mass estimated from the tool's drawing, to a centimetre",
        high=0.1,
    ),
    PlantKnob(
        "perception_position_m",
        "m",
        "distance by which the perceived task frame's origin is off, in a direction drawn "
        "from the seed",
        0.003,
        "camera-based workpiece pose estimation: 2.4 mm RMSE (RGB-D, battery disassembly, "
        "arXiv 2606.08152), 3.5 mm and 2.1° (FoundationPose, preprints.org 202606.0320)",
        high=0.05,
    ),
    PlantKnob(
        "perception_angle_deg",
        "deg",
        "angle by which the perceived task frame is turned, about an axis drawn from the seed",
        2.0,
        "camera-based workpiece pose estimation: 2.1° (FoundationPose, preprints.org 202606.0320)",
        high=20.0,
    ),
)
_KNOBS = {k.name: k for k in PLANT_KNOBS}

# The friction of the Panda's joints 1-7 as identified by Gaz, Cognetti, Oliva, Robuffo
# Giordano, De Luca, "Dynamic Identification of the Franka Emika Panda Robot With Retrieval of
# Feasible Parameters Using Penalty-Based Optimization", IEEE RA-L 4(4), 2019: a sigmoid of the
# joint velocity q̇ [rad/s],
#     τ_f(q̇) = φ1 / (1 + exp(−φ2 (q̇ + φ3))) − φ1 / (1 + exp(−φ2 φ3))   [Nm],
# Coulomb-like (±φ1/2) above a few tenths of a rad/s, smooth (viscous-like, slope φ1 φ2 / 4 at
# rest) below: the identified model has no stiction.
PANDA_FRICTION_PHI1 = (0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489)  # [Nm]
PANDA_FRICTION_PHI2 = (5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336)  # [s/rad]
PANDA_FRICTION_PHI3 = (0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526)
# [rad/s]
PANDA_COULOMB_FRICTION_NM = tuple(0.5 * p for p in PANDA_FRICTION_PHI1)  # the sigmoid's ±φ1/2


@dataclass(frozen=True)
class Plant:
    """A plant's name and its knobs' values (SI units, :data:`PLANT_KNOBS`' names)."""

    name: str
    values: Mapping[str, float]

    def __getitem__(self, knob: str) -> float:
        return float(self.values[knob])

    @property
    def ideal(self) -> bool:
        return all(v == 0.0 for v in self.values.values())

    def with_values(self, overrides: Mapping[str, float]) -> Plant:
        """This plant with some knobs changed (``--set plant.NAME=V``); raises
        :class:`~tactile_dsl.errors.TskillError` naming a knob that does not exist or a value
        outside its range."""
        values = dict(self.values)
        for name, value in overrides.items():
            knob = _KNOBS.get(name)
            if knob is None:
                raise TskillError(
                    f"--set plant.{name}: no such plant setting; {did_you_mean(name, _KNOBS)}"
                )
            if (why := knob.check(value)) is not None:
                raise TskillError(f"--set plant.{name}={value:g}: {why}")
            values[name] = float(value)
        changed = "" if values == dict(self.values) else "+"
        return Plant(self.name + changed, MappingProxyType(values))


PLANTS: Mapping[str, Plant] = MappingProxyType(
    {
        "ideal": Plant("ideal", MappingProxyType({k.name: 0.0 for k in PLANT_KNOBS})),
        "realistic": Plant(
            "realistic", MappingProxyType({k.name: k.realistic for k in PLANT_KNOBS})
        ),
    }
)
"""The named plants."""


def plant_named(name: str) -> Plant:
    """The plant called ``name``; raises naming the valid ones."""
    plant = PLANTS.get(name)
    if plant is None:
        raise TskillError(f"no plant '{name}'; {did_you_mean(name, PLANTS)}")
    return plant


def random_direction(rng: np.random.Generator) -> FloatArray:
    """A unit vector (3,) uniformly distributed over the sphere, drawn from ``rng``."""
    v = rng.standard_normal(3)
    n = float(np.linalg.norm(v))
    out: FloatArray = v / n if n > 0 else np.array([1.0, 0.0, 0.0])
    return out


def perceived_pose(
    plant: Plant, position: FloatArray, quaternion: FloatArray, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    """The task frame as perception reports it: ``position`` [m] off by the plant's
    ``perception_position_m`` in a direction drawn from ``rng``, ``quaternion`` (w, x, y, z)
    turned by ``perception_angle_deg`` about an axis drawn from it (world frame)."""
    offset = plant["perception_position_m"] * random_direction(rng)
    angle = math.radians(plant["perception_angle_deg"])
    turn = quat_exp(0.5 * angle * random_direction(rng))
    q = quat_mul(turn, np.asarray(quaternion, float))
    return np.asarray(position, float) + offset, q / np.linalg.norm(q)


@dataclass(frozen=True)
class MassErrors:
    """How the simulated arm's masses differ from the controller's model: each link's mass and
    inertia × ``link_factors`` (7,), the tool's mass × ``tool_factor``, its centre of mass
    moved by ``tool_com_offset`` (3,) [m] in the flange frame."""

    link_factors: FloatArray
    tool_factor: float
    tool_com_offset: FloatArray


def mass_errors(plant: Plant, rng: np.random.Generator) -> MassErrors:
    """The plant's mass errors, their signs and direction drawn from ``rng`` (link factors
    1 ± ``link_mass_error``, tool 1 ± ``tool_mass_error``, the centre of mass
    ``tool_com_error_m`` off in a random direction)."""
    signs = rng.choice(np.array([-1.0, 1.0]), size=7)
    tool_sign = float(rng.choice(np.array([-1.0, 1.0])))
    return MassErrors(
        1.0 + plant["link_mass_error"] * signs,
        1.0 + plant["tool_mass_error"] * tool_sign,
        plant["tool_com_error_m"] * random_direction(rng),
    )
