"""The lumped-parameter Euler-Bernoulli wing of the seed (section 5.2): bending and torsion, condensed.

Span coordinate x from the clamped root (the hinge) to the tip, m. n lumps at the nodes x_1 .. x_n;
the root element has length a l and the others l, with l = R / (n - 1 + a) so that they add up to R
(the seed's "l = R/n" does not; ``reference/structure.md`` 1.1). Bending: Hermite-cubic elements,
DOFs ordered translations first, rotations second (q = [w_1..w_n | theta_1..theta_n]); the massless
rotations are condensed out exactly, K~ = K11 - K12 K22^-1 K21 (dense). ``theta_sign = -1`` gives the
seed's convention theta = -dw/dx of Eqn (2); it flips K12 only and changes nothing else. Masses are
tributary (half of each adjacent element; the tip gets half of the last one, the clamp half of the
first). Torsion: a lumped chain with GJ and the polar inertia about the elastic axis; bending and
torsion couple through the mass offset e of the section centre of mass aft of the elastic axis
(2 x 2 mass blocks [[m, -S], [-S, J]]).

Units: EI in N m^2, GJ in N m^2, mass per length mu in kg/m, polar inertia per length in kg m, e in m.
Spanwise distributions may be numbers, arrays with one value per element, or callables of x evaluated
at element midpoints (stepped approximation of a smooth distribution).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

__all__ = ["LumpedBeam", "lumps_for_accuracy", "cantilever_flexibility", "CANTILEVER_BETA_L"]

#: roots of cos(bL) cosh(bL) = -1 (clamped-free bending)
CANTILEVER_BETA_L = (1.875104068711961, 4.694091132974175, 7.854757438237613, 10.995540734875467,
                     14.137168391046471)


def lumps_for_accuracy(modes: int, error_percent: float) -> int:
    """Smallest n with n > (2r - 1) pi / sqrt(eps), eps in per cent (the seed's accuracy rule, read with eps
    as a percentage: n = 20 for five modes at 2 %)."""
    if int(modes) != modes or modes < 1:
        raise ValueError(f"modes = {modes!r} must be a positive integer")
    if not (math.isfinite(error_percent) and error_percent > 0):
        raise ValueError(f"error_percent = {error_percent!r} must be positive (per cent)")
    bound = (2 * modes - 1) * math.pi / math.sqrt(error_percent)
    return int(math.floor(bound)) + 1


def _per_element(name: str, value, mids: np.ndarray, positive: bool = True) -> np.ndarray:
    if callable(value):
        arr = np.array([float(value(x)) for x in mids])
    else:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(mids.shape, float(arr))
        elif arr.shape != mids.shape:
            raise ValueError(f"{name} must be a number, a callable of x, or {mids.size} values (one per element), "
                             f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{name} must be positive everywhere, got minimum {arr.min():g}")
    if not positive and np.any(arr < 0):
        raise ValueError(f"{name} must be non-negative everywhere, got minimum {arr.min():g}")
    return arr


def cantilever_flexibility(x: np.ndarray, edges: np.ndarray, ei: np.ndarray) -> np.ndarray:
    """Exact flexibility matrix (m/N) of a clamped cantilever with piecewise-constant EI at points x.

    Unit-load method: f_ij = int_0^min(x_i, x_j) (x_i - s)(x_j - s) / EI(s) ds, element by element.
    """
    x = np.asarray(x, dtype=float)
    f = np.zeros((x.size, x.size))
    for e in range(ei.size):
        s0, s1 = edges[e], edges[e + 1]
        for i in range(x.size):
            for j in range(x.size):
                top = min(s1, x[i], x[j])
                if top <= s0:
                    continue
                xi, xj = x[i], x[j]
                # int (xi - s)(xj - s) ds = xi xj s - (xi + xj) s^2 / 2 + s^3 / 3
                g = lambda s: xi * xj * s - 0.5 * (xi + xj) * s * s + s**3 / 3.0  # noqa: E731
                f[i, j] += (g(top) - g(s0)) / ei[e]
    return f


@dataclass(frozen=True)
class Modes:
    """Natural frequencies (rad/s, ascending) and mass-normalised mode shapes (columns)."""

    omega: np.ndarray
    shapes: np.ndarray

    @property
    def hz(self) -> np.ndarray:
        return self.omega / (2 * math.pi)


class LumpedBeam:
    """A clamped-free lumped wing beam.

    Args:
        length: R, m (> 0).
        n: number of lumps (>= 1).
        ei: flexural rigidity EI(x), N m^2 (> 0).
        mu: mass per unit length, kg/m (> 0).
        a: root-element ratio, 0 < a <= n (the root element is a l long).
        gj: torsional rigidity GJ(x), N m^2 (> 0), optional.
        ip: polar mass moment of inertia per unit length about the elastic axis, kg m (> 0), optional.
        e: offset of the section centre of mass aft of the elastic axis, m (bending-torsion coupling).
        theta_sign: +1 (theta = dw/dx) or -1 (the seed's theta = -dw/dx).
    """

    def __init__(self, length: float, n: int, ei, mu, a: float = 1.0, gj=None, ip=None, e=0.0,
                 theta_sign: int = 1) -> None:
        if not (isinstance(length, (int, float)) and math.isfinite(length) and length > 0):
            raise ValueError(f"length = {length!r} must be a positive number (m)")
        if int(n) != n or n < 1:
            raise ValueError(f"n = {n!r} lumps: must be an integer >= 1")
        n = int(n)
        if not (math.isfinite(a) and 0 < a <= n):
            raise ValueError(f"a = {a!r}: the root-element ratio must be in (0, n] = (0, {n}]")
        if theta_sign not in (1, -1):
            raise ValueError(f"theta_sign = {theta_sign!r} must be +1 or -1")
        self.length, self.n, self.a, self.theta_sign = float(length), n, float(a), theta_sign
        self.l = self.length / (n - 1 + a)
        self.element_lengths = np.full(n, self.l)
        self.element_lengths[0] = a * self.l
        self.edges = np.concatenate([[0.0], np.cumsum(self.element_lengths)])
        self.x = self.edges[1:].copy()
        mids = 0.5 * (self.edges[:-1] + self.edges[1:])
        self.ei = _per_element("ei (EI)", ei, mids)
        self.mu = _per_element("mu (mass per length)", mu, mids)
        self.gj = None if gj is None else _per_element("gj (GJ)", gj, mids)
        self.ip = None if ip is None else _per_element("ip (polar inertia per length)", ip, mids)
        self.e = _per_element("e (mass-axis offset)", e, mids, positive=False)
        self._assemble()

    # ----------------------------------------------------------------------------------------- assembly
    def _assemble(self) -> None:
        n = self.n
        K = np.zeros((2 * (n + 1), 2 * (n + 1)))  # node-interleaved (w_0, th_0, w_1, th_1, ...)
        for el in range(n):
            L = self.element_lengths[el]
            k = self.ei[el] / L**3
            ke = k * np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                               [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]])
            idx = [2 * el, 2 * el + 1, 2 * el + 2, 2 * el + 3]
            K[np.ix_(idx, idx)] += ke
        free = np.arange(2, 2 * (n + 1))
        K = K[np.ix_(free, free)]
        order = np.concatenate([np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)])  # translations first
        K = K[np.ix_(order, order)]
        T = np.diag(np.concatenate([np.ones(n), self.theta_sign * np.ones(n)]))
        self.K_full = T @ K @ T
        self.K11 = self.K_full[:n, :n]
        self.K12 = self.K_full[:n, n:]
        self.K22 = self.K_full[n:, n:]
        self.K_tilde = self.K11 - self.K12 @ linalg.solve(self.K22, self.K12.T, assume_a="sym")
        self.K_tilde = 0.5 * (self.K_tilde + self.K_tilde.T)
        self.masses = self.tributary(self.mu)
        if self.gj is not None:
            kt = self.gj / self.element_lengths
            KT = np.diag(kt + np.concatenate([kt[1:], [0.0]]))
            KT -= np.diag(kt[1:], 1) + np.diag(kt[1:], -1)
            self.K_torsion = KT
        else:
            self.K_torsion = None
        self.polar = None if self.ip is None else self.tributary(self.ip)
        self.static_moment = self.tributary(self.mu * self.e)

    def tributary(self, per_length: np.ndarray) -> np.ndarray:
        """Lumped values of a per-element distribution: half of each adjacent element (tip: inner half only;
        the root half of the first element goes into the clamp)."""
        half = 0.5 * per_length * self.element_lengths
        out = half.copy()
        out[:-1] += half[1:]
        return out

    def tributary_loads(self, x_points: np.ndarray, forces: np.ndarray) -> np.ndarray:
        """Distribute point forces at span stations onto the lumps by linear interpolation (the tributary
        rule for loads between nodes; a force inboard of the first lump is shared with the clamp)."""
        x_points = np.asarray(x_points, dtype=float)
        forces = np.asarray(forces, dtype=float)
        nodes = np.concatenate([[0.0], self.x])
        out = np.zeros(self.n + 1)
        idx = np.clip(np.searchsorted(nodes, x_points, side="right") - 1, 0, self.n - 1)
        t = np.clip((x_points - nodes[idx]) / (nodes[idx + 1] - nodes[idx]), 0.0, 1.0)
        np.add.at(out, idx, (1 - t) * forces)
        np.add.at(out, idx + 1, t * forces)
        return out[1:]

    # ----------------------------------------------------------------------------------------- analysis
    def flexibility(self) -> np.ndarray:
        """inv(K~), m/N."""
        return linalg.inv(self.K_tilde)

    def static_deflection(self, forces: np.ndarray) -> np.ndarray:
        """Lump deflections (m) under lump forces (N)."""
        return linalg.solve(self.K_tilde, np.asarray(forces, dtype=float), assume_a="sym")

    def geometric_stiffness(self, tension: np.ndarray) -> np.ndarray:
        """String-type geometric stiffness (N/m) for element tensions N_e (N), e.g. centrifugal stiffening."""
        tension = np.asarray(tension, dtype=float)
        kg = tension / self.element_lengths
        K = np.diag(kg + np.concatenate([kg[1:], [0.0]]))
        K -= np.diag(kg[1:], 1) + np.diag(kg[1:], -1)
        return K

    def centrifugal_tension(self, omega_perp_sq: float) -> np.ndarray:
        """Element-midpoint tension N(x) = int_x^R mu Omega^2 xi d xi (N) for a spin Omega about an axis
        through the root normal to the span (omega_perp_sq = Omega^2, rad^2/s^2)."""
        mids = 0.5 * (self.edges[:-1] + self.edges[1:])
        # exact for piecewise-constant mu: int mu xi d xi element by element
        seg = self.mu * 0.5 * (self.edges[1:] ** 2 - self.edges[:-1] ** 2)
        outer = np.concatenate([np.cumsum(seg[::-1])[::-1][1:], [0.0]])
        own = self.mu * 0.5 * (self.edges[1:] ** 2 - mids**2)
        return omega_perp_sq * (outer + own)

    def bending_modes(self, extra_stiffness: np.ndarray | None = None) -> Modes:
        K = self.K_tilde if extra_stiffness is None else self.K_tilde + extra_stiffness
        return _modes(K, np.diag(self.masses))

    def torsion_modes(self) -> Modes:
        if self.K_torsion is None or self.polar is None:
            raise ValueError("torsion needs gj and ip")
        return _modes(self.K_torsion, np.diag(self.polar))

    def coupled_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """(M, K) of the coupled bending-torsion model, DOFs [w_1..w_n | twist_1..twist_n]."""
        if self.K_torsion is None or self.polar is None:
            raise ValueError("coupling needs gj and ip")
        n = self.n
        M = np.zeros((2 * n, 2 * n))
        M[:n, :n] = np.diag(self.masses)
        M[n:, n:] = np.diag(self.polar)
        M[:n, n:] = M[n:, :n] = -np.diag(self.static_moment)
        K = linalg.block_diag(self.K_tilde, self.K_torsion)
        return M, K

    def coupled_modes(self) -> Modes:
        return _modes(*reversed(self.coupled_matrices()))


def _modes(K: np.ndarray, M: np.ndarray) -> Modes:
    w2, shapes = linalg.eigh(K, M)
    return Modes(np.sqrt(np.maximum(w2, 0.0)), shapes)
