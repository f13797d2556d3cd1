"""fmav-mujoco: a MuJoCo simulator for insect-inspired flapping-wing micro air vehicles.

Quick tour::

    from fmav_mujoco import Simulator, vehicles, kinematics
    sim = Simulator(vehicles.load("fmav"), aero="quasi_steady")
    sim.set_kinematics(kinematics.Harmonic(frequency=25.0, stroke_amplitude_deg=120, pitch_advance=0.05))
    sim.step(sim.steps_per_wingbeat * 10)
    sim.loads.wing_left.force_world
"""

from . import kinematics, planform, vehicles
from .sim import SimulationDiverged, Simulator

__all__ = ["Simulator", "SimulationDiverged", "kinematics", "planform", "vehicles"]
__version__ = "0.1.0"
