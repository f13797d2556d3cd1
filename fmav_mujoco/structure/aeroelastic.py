"""Partitioned aeroelastic coupling: staggered hand-off and Aitken-relaxed strong coupling.

A step of the coupled problem is a fixed point F = A(S(F)): the structure S turns an interface load F
into a state, the aerodynamics A turn the state into a load. The staggered scheme does one pass with
the previous step's load; it is unstable once the fluid's added mass exceeds the structure's (the
ratio is about 1 for insect wings in air), whatever the step. Sub-iterating with Aitken's dynamic
relaxation (Kuettler & Wall 2008) converges to the monolithic solution (``reference/structure.md`` 6.3).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

__all__ = ["AitkenCoupler", "CouplingError"]


class CouplingError(RuntimeError):
    """The sub-iterations did not converge within the iteration limit."""


class AitkenCoupler:
    """Fixed-point iteration F_{k+1} = F_k + w_k r_k, r_k = A(S(F_k)) - F_k, with Aitken's w_k.

    Args:
        omega0: first relaxation factor (capped at ``omega_max`` on the first iteration).
        tol: convergence when |r| <= tol (1 + |F|) (relative, in the load's units).
        max_iter: iteration limit; more raises :class:`CouplingError`.
    """

    def __init__(self, omega0: float = 0.1, omega_max: float = 0.45, tol: float = 1e-10, max_iter: int = 100) -> None:
        if not (0 < omega0 <= 1 and 0 < omega_max <= 1):
            raise ValueError("omega0 and omega_max must be in (0, 1]")
        if not (math.isfinite(tol) and tol > 0) or int(max_iter) < 1:
            raise ValueError("tol must be positive and max_iter >= 1")
        self.omega0, self.omega_max, self.tol, self.max_iter = omega0, omega_max, tol, int(max_iter)
        self.iterations = 0

    def solve(self, load_from_load: Callable[[np.ndarray], np.ndarray], guess) -> np.ndarray:
        """The load F with F = load_from_load(F), starting from ``guess``."""
        F = np.atleast_1d(np.asarray(guess, dtype=float)).copy()
        r_old = None
        omega = min(self.omega0, self.omega_max)
        for k in range(1, self.max_iter + 1):
            r = np.atleast_1d(load_from_load(F)) - F
            if not np.all(np.isfinite(r)):
                raise CouplingError(f"non-finite residual at sub-iteration {k}")
            if np.linalg.norm(r) <= self.tol * (1.0 + np.linalg.norm(F)):
                self.iterations = k
                return F
            if r_old is not None:
                dr = r - r_old
                denom = float(dr @ dr)
                if denom > 0:
                    omega = -omega * float(r_old @ dr) / denom
            F = F + omega * r
            r_old = r
        raise CouplingError(f"aeroelastic sub-iterations did not converge in {self.max_iter} iterations "
                            f"(|r| = {np.linalg.norm(r):.3e})")
