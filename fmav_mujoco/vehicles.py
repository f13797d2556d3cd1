"""Vehicle definitions: one MJCF file per vehicle is the single source of truth.

A vehicle MJCF (Menagerie style, in ``models/``) carries, besides bodies, joints and actuators, its
aerodynamic and planform parameters as ``<custom>`` numerics named ``<vehicle>/<key>`` and a
``<text name="<vehicle>/planform" data="beta"/>``. Loading compiles the model, builds the planform,
and checks that every wing body's mass, centre of mass and inertia agree with a uniform plate of
that planform (the aero and structure models assume it), failing with one clear message otherwise.

Wing bodies are named ``wing_left`` / ``wing_right``; their joints and position actuators
``stroke_<side>``, ``deviation_<side>``, ``pitch_<side>``. A vehicle with a free joint flies; one
without (``robofly``) is a wing on a fixed base.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np

from .kinematics import Harmonic, Kinematics
from .planform import Planform

__all__ = ["VehicleSpec", "VehicleError", "load", "PRESETS", "wing_inertial"]

#: preset name -> file in fmav_mujoco.models
PRESETS = {"fmav": "scene.xml", "robofly": "robofly.xml", "hoverfly": "hoverfly.xml"}
SIDES = ("left", "right")
JOINTS = ("stroke", "deviation", "pitch")
_REQUIRED = ("fluid_density", "wing_length", "wing_aspect_ratio", "wing_r2_hat", "wing_pitch_axis", "wing_mass",
             "n_strips", "frequency", "stroke_amplitude_deg", "pitch_amplitude_deg", "pitch_sharpness")
INERTIA_TOLERANCE = 0.02


class VehicleError(ValueError):
    """A vehicle file that cannot be used: malformed MJCF, missing parameters, inconsistent wings."""


@dataclass
class VehicleSpec:
    """A compiled vehicle.

    Attributes:
        name: vehicle name (the prefix of its custom numerics).
        path: the MJCF file compiled.
        model: the compiled ``mujoco.MjModel`` (each Simulator takes its own copy).
        planform: wing planform in the wing frame (m).
        wing_mass: mass of one wing, kg.
        fluid_density: kg/m^3 (1.225 for air; 880 for the Robofly's mineral oil).
        n_strips: default number of aerodynamic strips per wing.
        sides: the wings present, ("left", "right") or ("left",).
        default_kinematics: the vehicle's nominal wingbeat.
        free: True when the vehicle body has a free joint.
        structure: the wings' :class:`~fmav_mujoco.structure.wing.WingStructure`, if the MJCF gives
            wing_EI_root and wing_GJ_root (optional: wing_EI_decay, wing_GJ_decay, wing_lumps,
            wing_damping).
    """

    name: str
    path: Path
    model: mujoco.MjModel
    planform: Planform
    wing_mass: float
    fluid_density: float
    n_strips: int
    sides: tuple[str, ...]
    default_kinematics: Kinematics
    free: bool
    structure: object = None

    @property
    def total_mass(self) -> float:
        """Mass of the whole vehicle (body and wings), kg."""
        root = self.model.body(f"wing_{self.sides[0]}").rootid[0]
        return float(self.model.body_subtreemass[root])

    @property
    def weight(self) -> float:
        """Weight of the whole vehicle, N."""
        return self.total_mass * float(np.linalg.norm(self.model.opt.gravity))

    def with_steps_per_wingbeat(self, steps: int, frequency: float | None = None) -> VehicleSpec:
        """A copy with its own MuJoCo model whose time step is 1 / (frequency * steps) s: ``steps``
        physics steps per wingbeat at ``frequency`` Hz (None: the default kinematics' frequency).
        This spec and its model are unchanged."""
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ValueError(f"steps = {steps!r} physics steps per wingbeat must be a positive integer")
        f = self.default_kinematics.frequency if frequency is None else frequency
        if not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise ValueError(f"frequency = {frequency!r} Hz must be a positive finite number")
        model = copy.copy(self.model)
        model.opt.timestep = 1.0 / (float(f) * int(steps))
        return replace(self, model=model)


def _model_path(name_or_path: str | Path) -> Path:
    if str(name_or_path) in PRESETS:
        return Path(str(resources.files("fmav_mujoco.models").joinpath(PRESETS[str(name_or_path)])))
    path = Path(name_or_path)
    if not path.exists():
        raise VehicleError(f"no vehicle preset or file named {str(name_or_path)!r}; presets: {sorted(PRESETS)}")
    return path


def load(name_or_path: str | Path = "fmav") -> VehicleSpec:
    """Compile a preset (``"fmav"``, ``"robofly"``) or an MJCF file and check it."""
    path = _model_path(name_or_path)
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise VehicleError(f"could not compile {path.name}: {exc}") from None
    return from_model(model, path)


def from_model(model: mujoco.MjModel, path: Path | str = "<model>") -> VehicleSpec:
    path = Path(path)
    texts = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i):
            bytes(model.text_data[model.text_adr[i]:model.text_adr[i] + model.text_size[i]]).split(b"\0")[0].decode()
        for i in range(model.ntext)
    }
    planform_texts = [k for k in texts if k.endswith("/planform")]
    if len(planform_texts) != 1:
        raise VehicleError(f"{path.name}: expected one <text name='VEHICLE/planform'> in <custom>, "
                           f"found {planform_texts}")
    name = planform_texts[0].split("/")[0]
    numerics = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i):
            model.numeric_data[model.numeric_adr[i]:model.numeric_adr[i] + model.numeric_size[i]].copy()
        for i in range(model.nnumeric)
    }
    missing = [k for k in _REQUIRED if f"{name}/{k}" not in numerics]
    if missing:
        raise VehicleError(f"{path.name}: missing <numeric name='{name}/KEY'> for KEY in {missing}")
    num = {k: float(numerics[f"{name}/{k}"][0]) for k in _REQUIRED}
    for key in ("fluid_density", "wing_length", "wing_aspect_ratio", "wing_mass", "n_strips", "frequency"):
        if not (math.isfinite(num[key]) and num[key] > 0):
            raise VehicleError(f"{path.name}: {name}/{key} = {num[key]!r} must be positive")
    kind = texts[planform_texts[0]].strip()
    if kind != "beta":
        raise VehicleError(f"{path.name}: planform kind {kind!r} is not supported; supported: 'beta'")
    try:
        planform = Planform.beta(num["wing_length"], num["wing_aspect_ratio"], num["wing_r2_hat"],
                                 pitch_axis_fraction=num["wing_pitch_axis"], name=f"{name} wing")
    except ValueError as exc:
        raise VehicleError(f"{path.name}: {exc}") from None
    sides = tuple(s for s in SIDES if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"wing_{s}") >= 0)
    if not sides:
        raise VehicleError(f"{path.name}: no body named wing_left or wing_right")
    for side in sides:
        for j in JOINTS:
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{j}_{side}") < 0:
                raise VehicleError(f"{path.name}: wing_{side} lacks the hinge joint '{j}_{side}'")
            if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{j}_{side}") < 0:
                raise VehicleError(f"{path.name}: no position actuator named '{j}_{side}'")
        _check_wing_inertia(model, f"wing_{side}", planform, num["wing_mass"], path)
    free = bool(np.any(model.jnt_type == mujoco.mjtJoint.mjJNT_FREE))
    kin = Harmonic(
        frequency=num["frequency"],
        stroke_amplitude_deg=num["stroke_amplitude_deg"],
        pitch_amplitude_deg=num["pitch_amplitude_deg"],
        pitch_sharpness=num["pitch_sharpness"],
    )
    return VehicleSpec(name=name, path=path, model=model, planform=planform, wing_mass=num["wing_mass"],
                       fluid_density=num["fluid_density"], n_strips=int(num["n_strips"]), sides=sides,
                       default_kinematics=kin, free=free, structure=_structure(name, numerics, path))


def _structure(name: str, numerics: dict, path: Path):
    def get(key, default=None):
        v = numerics.get(f"{name}/{key}")
        return default if v is None else float(v[0])

    ei, gj = get("wing_EI_root"), get("wing_GJ_root")
    if ei is None or gj is None:
        return None
    from .structure.wing import WingStructure

    for key, value in (("wing_EI_root", ei), ("wing_GJ_root", gj)):
        if not (math.isfinite(value) and value > 0):
            raise VehicleError(f"{path.name}: {name}/{key} = {value!r} must be positive")
    return WingStructure(ei_root=ei, gj_root=gj, ei_decay=get("wing_EI_decay", 0.0), gj_decay=get("wing_GJ_decay", 0.0),
                         lumps=int(get("wing_lumps", 20)), damping=get("wing_damping", 0.03))


def wing_inertial(planform: Planform, mass: float, thickness: float = 2e-4) -> str:
    """The MJCF ``<inertial>`` element of a uniform-plate wing of this planform (wing frame)."""
    com, inertia = planform.thin_plate_inertia(mass, thickness)
    full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    return (f'<inertial pos="{com[0]:.8g} {com[1]:.8g} {com[2]:.8g}" mass="{mass:.8g}" '
            f'fullinertia="{" ".join(f"{v:.8g}" for v in full)}"/>')


def _check_wing_inertia(model, body: str, planform: Planform, mass: float, path: Path) -> None:
    b = model.body(body)
    com, inertia = planform.thin_plate_inertia(mass)
    model_mass = float(b.mass[0])
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, b.iquat)
    rot = rot.reshape(3, 3)
    model_inertia = rot @ np.diag(b.inertia) @ rot.T
    problems = []
    if abs(model_mass - mass) > INERTIA_TOLERANCE * mass:
        problems.append(f"mass {model_mass:.4g} kg vs {mass:.4g} kg")
    if np.linalg.norm(b.ipos - com) > INERTIA_TOLERANCE * planform.length:
        problems.append(f"centre of mass {np.round(b.ipos, 5).tolist()} m vs {np.round(com, 5).tolist()} m")
    rel = np.linalg.norm(model_inertia - inertia) / np.linalg.norm(inertia)
    if rel > INERTIA_TOLERANCE:
        problems.append(f"inertia differs by {100 * rel:.1f} % (Frobenius)")
    if problems:
        raise VehicleError(
            f"{path.name}: {body}'s inertial contradicts its planform ({planform.name}, wing mass {mass:g} kg): "
            + "; ".join(problems)
            + f". A uniform plate of this planform has {wing_inertial(planform, mass)}"
        )
