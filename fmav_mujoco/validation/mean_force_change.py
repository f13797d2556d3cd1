"""The hover wake-management bar read on the mean force vector (:mod:`.hover_wake_ensemble`).

Each complete pair of the ensemble gives four numbers, the mean drag and lift coefficients of its
managed and its unmanaged run (cycles 2 to the last, on U_max and the chord). The force is resolved
in the stroke frame: drag opposes the stroke, lift is normal to it (over a hover cycle the mean
inertial F_X is about 0, so the drag shows only in that frame). With F = (drag, lift) the ensemble
means F_m and F_u give the change vector

    delta = (F_m - F_u) / |F_u|

(dimensionless, components drag and lift; drag -F_X sign(dX/dt) and lift F_Y, on 1/2 rho U_max^2 c
per unit span). The stroke frame turns over with each half-stroke, so (drag, lift) is the mean of
the force resolved in it, not of the inertial force (whose mean is about (0, lift)). With drag far
above lift (delayed rotation: 1.95 against 0.28) the disc |delta| < 3 % allows a lift change of up
to 3 % of |F|, some 21 % of that lift: the reading weighs a change by the force it is part of.

Its covariance comes from the pairs' 4 x 4 sample covariance by the delta method, and its 95 %
confidence region is the ellipse (d - delta)^T C^-1 (d - delta) <= T^2, with T^2 Hotelling's
quantile for a 2-vector mean over n pairs, 2 (n - 1) / (n - 2) F_0.95(2, n - 2). The verdict
against the bar b: "pass" if the whole ellipse lies inside the disc |d| < b, "fail" if it lies
wholly outside it, else "undecided". The ellipse holds every direction at once, so the verdict is
conservative for the one number |delta|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .batch_means import batch_standard_error

#: boundary points of the first search for the ellipse's nearest and farthest |d|
ELLIPSE_POINTS = 1024


@dataclass(frozen=True)
class ForceChange:
    """The mean-force change of an ensemble's complete pairs.

    pairs: complete pairs used; mean_managed, mean_unmanaged: ensemble mean (drag, lift) coefficients
    of each arm, stroke frame, on U_max; delta: (drag, lift) change as a fraction of |F_unmanaged|;
    norm: |delta|; covariance: 2 x 2 of delta, (drag, lift) order; radius: square root of the 95 %
    T^2 quantile; nearest, farthest: the smallest and largest |d| over the 95 % ellipse (nearest 0
    where it holds the origin); verdict: "pass", "fail" or "undecided" against ``bar``;
    batch_standard_error: the (drag, lift) standard errors of delta by batch means over consecutive
    blocks of ``block`` pairs (nan below 2 blocks), a check on the independence of neighbouring
    pairs that the covariance assumes (not used by the verdict).
    """

    pairs: int
    mean_managed: tuple[float, float]
    mean_unmanaged: tuple[float, float]
    delta: tuple[float, float]
    norm: float
    covariance: np.ndarray
    radius: float
    nearest: float
    farthest: float
    verdict: str
    bar: float
    batch_standard_error: tuple[float, float] = (math.nan, math.nan)


def hotelling_radius95(n: int) -> float:
    """sqrt(T^2_0.95) for the mean of a 2-vector over n samples: sqrt(2 (n - 1) / (n - 2) F_0.95(2, n - 2));
    inf below 3 samples (no finite region)."""
    if n < 3:
        return math.inf
    from scipy.stats import f

    return math.sqrt(2.0 * (n - 1) / (n - 2) * float(f.ppf(0.95, 2, n - 2)))


def _checked_ellipse(center, covariance, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(centre, eigenvalues, eigenvectors) of a valid ellipse, or ValueError."""
    c = np.asarray(center, dtype=float)
    cov = np.asarray(covariance, dtype=float)
    if c.shape != (2,) or cov.shape != (2, 2) or not (np.isfinite(c).all() and np.isfinite(cov).all()):
        raise ValueError(f"need a finite 2-vector centre and 2 x 2 covariance, got {c!r} and {cov!r}")
    if not (isinstance(radius, (int, float, np.floating, np.integer)) and math.isfinite(radius) and radius >= 0.0):
        raise ValueError(f"radius {radius!r} must be a finite number >= 0")
    if abs(cov[0, 1] - cov[1, 0]) > 1e-12 * max(1e-300, float(np.abs(cov).max())):
        raise ValueError(f"covariance {cov!r} is not symmetric")
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    if w.min() < -1e-12 * max(1e-300, float(w.max())):
        raise ValueError(f"covariance {cov!r} is not positive semi-definite (eigenvalues {w})")
    return c, np.clip(w, 0.0, None), v


def ellipse_boundary(center: np.ndarray, covariance: np.ndarray, radius: float,
                     theta: np.ndarray | None = None) -> np.ndarray:
    """(2, m) points of the boundary of (d - center)^T C^-1 (d - center) = radius^2 at the angles
    ``theta`` (rad; default ``ELLIPSE_POINTS`` evenly spaced) of its parametrisation
    center + sum_i radius sqrt(w_i) e_i (cos, sin)_i over C's eigenpairs (w_i, e_i); in the units of
    ``center``. A singular C gives a segment or a point. ValueError as :func:`ellipse_norm_range`."""
    c, w, v = _checked_ellipse(center, covariance, radius)
    if theta is None:
        theta = np.linspace(0.0, 2.0 * math.pi, ELLIPSE_POINTS, endpoint=False)
    return _boundary(c, v * (radius * np.sqrt(w)), theta)


def _boundary(c: np.ndarray, axes: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """c + axes (cos theta, sin theta): the boundary points of an ellipse whose columns of ``axes``
    are its semi-axes."""
    return c[:, None] + axes @ np.vstack([np.cos(theta), np.sin(theta)])


def ellipse_norm_range(center: np.ndarray, covariance: np.ndarray, radius: float) -> tuple[float, float]:
    """(nearest, farthest) Euclidean norm over the ellipse (d - center)^T C^-1 (d - center) <= radius^2,
    C = ``covariance`` (2 x 2, symmetric positive semi-definite; a singular C gives a segment, radius
    0 a point); nearest is 0 where the ellipse holds the origin. Found on the boundary: the best of
    ``ELLIPSE_POINTS`` evenly spaced points, then refined about it (to 1e-9 of the semi-axis).

    Raises:
        ValueError: for a centre or covariance that is not finite, a covariance that is not 2 x 2
            symmetric positive semi-definite, or a radius that is negative or not finite.
    """
    c, w, v = _checked_ellipse(center, covariance, radius)
    semi = radius * np.sqrt(w)
    axes = v * semi  # columns: the semi-axes
    # the origin in the ellipse's own coordinates: inside where sum (p_i / semi_i)^2 <= 1, a
    # degenerate axis (semi_i ~ 0) admitting only p_i ~ 0
    p = v.T @ (-c)
    tol = 1e-12 * (float(np.hypot(*c)) + float(semi.max()) + 1e-300)
    flat = semi <= tol
    inside = bool(np.all(np.abs(p[flat]) <= tol) and np.sum((p[~flat] / semi[~flat]) ** 2) <= 1.0)

    def extreme(sign: float) -> float:
        theta = np.linspace(0.0, 2.0 * math.pi, ELLIPSE_POINTS, endpoint=False)
        step = theta[1]
        best = 0.0
        for _ in range(6):  # zoom in about the best point: the spacing falls 64-fold a round
            r = np.hypot(*_boundary(c, axes, theta))
            i = int(np.argmax(sign * r))
            best = float(theta[i])
            theta = best + np.linspace(-step, step, 129)
            step /= 64.0
        return float(np.hypot(*_boundary(c, axes, np.array([best])))[0])

    return (0.0 if inside else extreme(-1.0)), extreme(1.0)


def force_change(drag_managed: np.ndarray, lift_managed: np.ndarray, drag_unmanaged: np.ndarray,
                 lift_unmanaged: np.ndarray, bar: float = 0.03, block: int = 10) -> ForceChange:
    """The mean-force change of n complete pairs (module docstring): arrays of each pair's mean drag
    and lift coefficients (stroke frame), aligned by pair and in the order of the ensemble's ladder
    (for the batch means over ``block`` consecutive pairs). Fewer than 3 pairs give the point estimate
    with an infinite ellipse ("undecided").

    Raises:
        ValueError: for arrays that are not one-dimensional, of unequal length or not finite, a zero
            mean unmanaged force, a bar that is not finite and > 0, or a block below 1.
    """
    if not (isinstance(block, (int, np.integer)) and block >= 1):
        raise ValueError(f"block {block!r} must be an integer >= 1 (pairs)")
    arms = [np.asarray(a, dtype=float) for a in (drag_managed, lift_managed, drag_unmanaged, lift_unmanaged)]
    if any(a.ndim != 1 for a in arms):
        raise ValueError(f"one value per pair: 1-D arrays needed, got shapes {[a.shape for a in arms]}")
    if len({a.size for a in arms}) != 1:
        raise ValueError("drag and lift of both arms need one value per pair (arrays of equal length), got "
                         f"{[a.size for a in arms]}")
    x = np.column_stack(arms)  # per pair: drag managed, lift managed, drag unmanaged, lift unmanaged
    if not np.isfinite(x).all():
        raise ValueError("the pairs' mean coefficients must be finite (a diverged run belongs out of the pairs)")
    if not (math.isfinite(bar) and bar > 0.0):
        raise ValueError(f"bar {bar!r} must be finite and > 0")
    n = len(x)
    if n == 0:
        raise ValueError("no complete pair")
    mean = x.mean(axis=0)
    f_m, f_u = mean[:2], mean[2:]
    size = float(np.hypot(*f_u))
    if size == 0.0:
        raise ValueError("the unmanaged mean force is zero: no relative change")
    delta = (f_m - f_u) / size
    norm = float(np.hypot(*delta))
    means = (float(f_m[0]), float(f_m[1])), (float(f_u[0]), float(f_u[1])), (float(delta[0]), float(delta[1]))
    if n < 3:
        return ForceChange(n, *means, norm, np.full((2, 2), math.inf), math.inf, 0.0, math.inf, "undecided", bar)
    # d delta / d f_m = I / |f_u|; d delta / d f_u = -(I + delta u^T) / |f_u|, u = f_u / |f_u|
    jac = np.hstack([np.eye(2), -(np.eye(2) + np.outer(delta, f_u / size))]) / size
    pair_cov = np.cov(x.T) / n
    cov = jac @ pair_cov @ jac.T
    # J C J^T is positive semi-definite; rounding can leave a tiny negative eigenvalue where the pairs'
    # scatter is (nearly) degenerate (identical arms, or arms a constant apart), which the ellipse
    # would refuse: such eigenvalues are set to 0 (the rounding scale: the terms that cancel, |J| |C| |J|^T),
    # anything more negative is an error
    w, v = np.linalg.eigh(0.5 * (cov + cov.T))
    scale = float(np.trace(np.abs(jac) @ np.abs(pair_cov) @ np.abs(jac).T))
    if w.min() < -1e-9 * max(scale, 1e-300):
        raise ValueError(f"the change's covariance is not positive semi-definite (eigenvalues {w})")
    cov = (v * np.clip(w, 0.0, None)) @ v.T
    radius = hotelling_radius95(n)
    nearest, farthest = ellipse_norm_range(delta, cov, radius)
    verdict = "pass" if farthest < bar else "fail" if nearest > bar else "undecided"
    se = batch_standard_error((x - mean) @ jac.T, block)  # each pair's linearised contribution to delta
    batch = (float(se[0]), float(se[1]))
    return ForceChange(n, *means, norm, cov, radius, nearest, farthest, verdict, bar, batch)
