"""The wingbeat actuation map: four control channels on top of a harmonic wingbeat.

Channels (all in radians or fractions, as offsets from a base :class:`~fmav_mujoco.kinematics.Harmonic`):

* ``thrust``: symmetric stroke amplitude change, rad;
* ``roll``: left-minus-right stroke amplitude difference, rad (left +roll/2, right -roll/2);
* ``pitch``: mean stroke offset change, rad, positive forward;
* ``yaw``: split-cycle difference: left downstroke fraction -yaw, right +yaw.

The same function serves the controllers and the trim module's control derivatives, so their signs
always agree. Changes must be applied at the start of a downstroke (``Simulator.on_wingbeat``).
"""

from __future__ import annotations

import math

import numpy as np

from ..kinematics import I_SPLIT, I_STROKE_AMP, I_STROKE_OFF

CHANNELS = ("thrust", "roll", "pitch", "yaw")
MAX_REACH = math.radians(120.0)


def apply_channels(base: np.ndarray, out: np.ndarray, thrust: float = 0.0, roll: float = 0.0,
                   pitch: float = 0.0, yaw: float = 0.0) -> None:
    """Write base harmonic parameters (2, N_PARAMS) plus channel offsets into out (in place).

    Values are clipped to what the kinematics allow: amplitude in [0.2, pi] rad, stroke reach
    |offset| + amplitude / 2 <= 120 deg, downstroke fraction in [0.3, 0.7].
    """
    out[:] = base
    amp = base[:, I_STROKE_AMP] + thrust + np.array([0.5 * roll, -0.5 * roll])
    amp = np.clip(amp, 0.2, math.pi)
    off = base[:, I_STROKE_OFF] + pitch
    lim = MAX_REACH - 0.5 * amp
    out[:, I_STROKE_AMP] = amp
    out[:, I_STROKE_OFF] = np.clip(off, -lim, lim)
    out[:, I_SPLIT] = np.clip(base[:, I_SPLIT] + np.array([-yaw, yaw]), 0.3, 0.7)
