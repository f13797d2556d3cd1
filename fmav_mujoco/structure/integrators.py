"""Implicit time integrators for the linear structural system M a + C v + K d = F(t) (SI).

Newmark average acceleration (beta = 1/4, gamma = 1/2: unconditionally stable, no numerical damping,
period elongation ~ (omega h)^2 / 12) and the generalised-alpha method of Chung & Hulbert (1993),
whose high-frequency spectral radius is rho_inf (0.8-0.9 damps the spurious upper lumped modes).
The wing is stiff (omega_max / omega_1 ~ 800 at n = 20): never integrate it explicitly, and not with
MuJoCo's integrators, which treat positional stiffness explicitly (``reference/structure.md`` 6).

Both factor their effective matrix once per step size, so a step is one back-substitution.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import linalg

__all__ = ["Newmark", "GeneralizedAlpha", "modal_damping"]


def modal_damping(M: np.ndarray, K: np.ndarray, zeta: float) -> np.ndarray:
    """Damping matrix giving every mode the damping ratio zeta: C = M Phi diag(2 zeta omega) Phi^T M."""
    if not (math.isfinite(zeta) and zeta >= 0):
        raise ValueError(f"zeta = {zeta!r} must be a non-negative damping ratio")
    w2, phi = linalg.eigh(K, M)
    omega = np.sqrt(np.maximum(w2, 0.0))
    return M @ phi @ np.diag(2.0 * zeta * omega) @ phi.T @ M


class _Integrator:
    def __init__(self, M, K, C=None, h: float = 1e-3) -> None:
        self.M = np.atleast_2d(np.asarray(M, dtype=float))
        self.K = np.atleast_2d(np.asarray(K, dtype=float))
        self.C = np.zeros_like(self.M) if C is None else np.atleast_2d(np.asarray(C, dtype=float))
        if not (math.isfinite(h) and h > 0):
            raise ValueError(f"time step h = {h!r} must be positive (s)")
        if self.M.shape != self.K.shape or self.C.shape != self.K.shape:
            raise ValueError("M, C and K must be square matrices of the same size")
        self.h = float(h)

    def initial_acceleration(self, d, v, F) -> np.ndarray:
        return linalg.solve(self.M, np.asarray(F, dtype=float) - self.C @ v - self.K @ d)


class Newmark(_Integrator):
    """Newmark-beta; defaults are the average-acceleration rule (beta 1/4, gamma 1/2)."""

    def __init__(self, M, K, C=None, h: float = 1e-3, beta: float = 0.25, gamma: float = 0.5) -> None:
        super().__init__(M, K, C, h)
        self.beta, self.gamma = beta, gamma
        h = self.h
        self._lu = linalg.lu_factor(self.M + gamma * h * self.C + beta * h * h * self.K)

    def step(self, d, v, a, F_next):
        """(d, v, a) at t + h from (d, v, a) at t and the load F at t + h."""
        h, b, g = self.h, self.beta, self.gamma
        d_pred = d + h * v + (0.5 - b) * h * h * a
        v_pred = v + (1.0 - g) * h * a
        a_new = linalg.lu_solve(self._lu, np.asarray(F_next, dtype=float) - self.C @ v_pred - self.K @ d_pred)
        return d_pred + b * h * h * a_new, v_pred + g * h * a_new, a_new


class GeneralizedAlpha(_Integrator):
    """Chung & Hulbert generalised-alpha with high-frequency spectral radius rho_inf in [0, 1].

    Equilibrium at M a_{n+1-am} + C v_{n+1-af} + K d_{n+1-af} = F_{n+1-af} with
    am = (2 rho - 1)/(rho + 1), af = rho/(rho + 1), gamma = 1/2 - am + af, beta = (1 - am + af)^2 / 4.
    """

    def __init__(self, M, K, C=None, h: float = 1e-3, rho_inf: float = 0.9) -> None:
        super().__init__(M, K, C, h)
        if not (0.0 <= rho_inf <= 1.0):
            raise ValueError(f"rho_inf = {rho_inf!r} must be in [0, 1]")
        self.rho_inf = rho_inf
        self.am = (2 * rho_inf - 1) / (rho_inf + 1)
        self.af = rho_inf / (rho_inf + 1)
        self.gamma = 0.5 - self.am + self.af
        self.beta = 0.25 * (1 - self.am + self.af) ** 2
        h, b, g, am, af = self.h, self.beta, self.gamma, self.am, self.af
        self._lu = linalg.lu_factor((1 - am) * self.M + (1 - af) * g * h * self.C + (1 - af) * b * h * h * self.K)

    def step(self, d, v, a, F_next, F_now=None):
        """(d, v, a) at t + h; the load at t + h - af h is interpolated from F_now (default F_next) and F_next."""
        h, b, g, am, af = self.h, self.beta, self.gamma, self.am, self.af
        F_next = np.asarray(F_next, dtype=float)
        F_now = F_next if F_now is None else np.asarray(F_now, dtype=float)
        d_pred = d + h * v + (0.5 - b) * h * h * a
        v_pred = v + (1 - g) * h * a
        rhs = ((1 - af) * F_next + af * F_now - am * (self.M @ a)
               - self.C @ ((1 - af) * v_pred + af * v) - self.K @ ((1 - af) * d_pred + af * d))
        a_new = linalg.lu_solve(self._lu, rhs)
        return d_pred + b * h * h * a_new, v_pred + g * h * a_new, a_new
