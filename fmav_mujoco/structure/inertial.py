"""Rotating-frame loads on the lumped wing beam (``reference/structure.md`` 5).

The wing frame rotates with angular velocity omega = (p, q, s) and angular acceleration alpha (both
in the wing frame: x span, y chord, z normal, rad/s and rad/s^2) -- taken from the wing's rotation
matrices (MuJoCo's body velocities), not from Euler-angle rates, which the seed's Eqn (1) uses and
which hold only for small angles. The hinge accelerates with a_hinge (m/s^2, wing frame). For a lump
of mass m at span x on the elastic axis, the out-of-plane equation is

    m [w'' - (p^2 + q^2) w] + (K~ w)_i + (K_G w)_i = A_i - m (a_z + (p s - q') x)

with K_G the centrifugal (string) stiffness of the tension N(x) = int_x^R mu (q^2 + s^2) xi d xi.
The right-hand inertial term is the seed's applied load F1 (Eqn 3, with its lost double dots restored).
"""

from __future__ import annotations

import numpy as np

from .beam import LumpedBeam

__all__ = ["applied_inertial_load", "rotating_stiffness"]


def applied_inertial_load(beam: LumpedBeam, omega_wing, alpha_wing, a_hinge_wing=(0.0, 0.0, 0.0)) -> np.ndarray:
    """F1 per lump (N, along the wing-frame z): -m_i (a_z + (p s - qdot) x_i)."""
    p, q, s = (float(v) for v in omega_wing)
    qdot = float(alpha_wing[1])
    az = float(a_hinge_wing[2])
    return -beam.masses * (az + (p * s - qdot) * beam.x)


def rotating_stiffness(beam: LumpedBeam, omega_wing) -> np.ndarray:
    """Stiffness added by the rotation (N/m): centrifugal stiffening K_G minus the softening m (p^2 + q^2)."""
    p, q, s = (float(v) for v in omega_wing)
    return beam.geometric_stiffness(beam.centrifugal_tension(q * q + s * s)) - np.diag(beam.masses * (p * p + q * q))
