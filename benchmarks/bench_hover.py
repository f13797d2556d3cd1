"""Wingbeats per wall-second of the quasi-steady hover, next to the bare MuJoCo step of the same model.

Cases, measured interleaved in one process (best of several repeats, after a warm-up that also
compiles the numba kernels):

* ``bare mj_step``: ``mujoco.mj_step`` of the same model in a Python loop, no aerodynamics, the
  servo targets left fixed (the floor any Python-stepped simulator pays);
* ``Simulator, aero none``: the full stepping loop (kinematics, servo targets, step1/step2, load
  injection) with zero loads;
* ``Simulator, quasi-steady``: the same with the quasi-steady tier, two wings x 16 strips;
* ``closed-loop hover (QS)``: the quasi-steady hover with the controller attached (what the demo flies);
* ``Simulator, QS + flexible wings``: the quasi-steady tier with the lumped-beam wings (20 lumps each).
"""

from __future__ import annotations

import time

import mujoco

from fmav_mujoco import Simulator, vehicles
from fmav_mujoco.control.controllers import HoverController
from fmav_mujoco.control.trim import control_derivatives, trim


def _time(fn, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run(quick: bool = False) -> dict[str, float]:
    vehicle = vehicles.load("fmav")
    wingbeats = 10 if quick else 50
    repeats = 2 if quick else 5
    tr = trim(vehicle)
    control_derivatives(tr, vehicle)
    sims = {
        "aero none": Simulator(vehicle, aero="none", kinematics=tr.kinematics.replace()),
        "quasi-steady": Simulator(vehicle, kinematics=tr.kinematics.replace()),
        "flexible": Simulator(vehicle, kinematics=tr.kinematics.replace(), structure="flexible"),
    }
    hover = Simulator(vehicle, kinematics=tr.kinematics.replace())
    HoverController(hover, tr, yaw_setpoint=0.0)
    spw = hover.steps_per_wingbeat
    n = wingbeats * spw
    bare_model = vehicle.model
    bare_data = mujoco.MjData(bare_model)

    key = mujoco.mj_name2id(bare_model, mujoco.mjtObj.mjOBJ_KEY, "hover")

    def bare():
        mujoco.mj_resetDataKeyframe(bare_model, bare_data, key)
        for _ in range(n):
            mujoco.mj_step(bare_model, bare_data)

    cases = {
        "bare mj_step": bare,
        "Simulator, aero none": lambda: sims["aero none"].step(n),
        "Simulator, quasi-steady": lambda: sims["quasi-steady"].step(n),
        "closed-loop hover (QS)": lambda: hover.step(n),
        "Simulator, QS + flexible wings": lambda: sims["flexible"].step(n),
    }
    for fn in cases.values():  # warm-up (numba compilation, caches)
        fn()
    times = {k: float("inf") for k in cases}
    for _ in range(repeats):  # interleaved, so machine noise hits every case alike
        for k, fn in cases.items():
            times[k] = min(times[k], _time(fn, 1))
    base = times["bare mj_step"]
    print(f"\nQS hover benchmark: fmav, {spw} steps per wingbeat, {hover.strips.n} strips per wing, "
          f"{wingbeats} wingbeats per case, best of {repeats}")
    print(f"{'case':<32} {'us/step':>9} {'wingbeats/s':>12} {'x bare mj_step':>15}")
    result = {}
    for k, t in times.items():
        wbps = wingbeats / t
        result[k] = wbps
        print(f"{k:<32} {1e6 * t / n:9.2f} {wbps:12.1f} {t / base:15.2f}")
    return result


if __name__ == "__main__":
    run()
