"""The hover wake-management bar read on the mean force vector (:mod:`.hover_wake_ensemble`).

Each complete pair of the ensemble gives four numbers, the mean drag and lift coefficients of its
managed and its unmanaged run (cycles 2 to the last, on U_max and the chord). The force is resolved
in the stroke frame: drag opposes the stroke, lift is normal to it (over a hover cycle the mean
inertial F_X is about 0, so the drag shows only in that frame). With F = (drag, lift) the ensemble
means F_m and F_u give the change vector

    delta = (F_m - F_u) / |F_u|

(dimensionless, components drag and lift). Its covariance comes from the pairs' 4 x 4 sample
covariance by the delta method, and its 95 % confidence region is the ellipse
(d - delta)^T C^-1 (d - delta) <= T^2, with T^2 Hotelling's quantile for a 2-vector mean over n
pairs, 2 (n - 1) / (n - 2) F_0.95(2, n - 2). The verdict against the bar b: "pass" if the whole
ellipse lies inside the disc |d| < b, "fail" if it lies wholly outside it, else "undecided". The
ellipse holds every direction at once, so the verdict is conservative for the one number |delta|.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: boundary points at which the ellipse's nearest and farthest |d| are taken (their relative error
#: is about (2 pi / n)^2 / 2, 1e-6 of the ellipse's size)
ELLIPSE_POINTS = 4096


@dataclass(frozen=True)
class ForceChange:
    """The mean-force change of an ensemble's complete pairs.

    pairs: complete pairs used; mean_managed, mean_unmanaged: ensemble mean (drag, lift) coefficients
    of each arm, stroke frame, on U_max; delta: (drag, lift) change as a fraction of |F_unmanaged|;
    norm: |delta|; covariance: 2 x 2 of delta, (drag, lift) order; radius: square root of the 95 %
    T^2 quantile; nearest, farthest: the smallest and largest |d| over the 95 % ellipse (nearest 0
    where it holds the origin); verdict: "pass", "fail" or "undecided" against ``bar``.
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


def hotelling_radius95(n: int) -> float:
    """sqrt(T^2_0.95) for the mean of a 2-vector over n samples: sqrt(2 (n - 1) / (n - 2) F_0.95(2, n - 2));
    nan below 3 samples."""
    if n < 3:
        return math.nan
    from scipy.stats import f

    return math.sqrt(2.0 * (n - 1) / (n - 2) * float(f.ppf(0.95, 2, n - 2)))


def ellipse_norm_range(center: np.ndarray, covariance: np.ndarray, radius: float) -> tuple[float, float]:
    """(nearest, farthest) Euclidean norm over the ellipse (d - center)^T C^-1 (d - center) <= radius^2,
    C = ``covariance`` (2 x 2, symmetric positive semi-definite); nearest is 0 where the ellipse holds
    the origin. Taken over ``ELLIPSE_POINTS`` points of the boundary.

    Raises:
        ValueError: for a centre or covariance that is not finite, a covariance that is not 2 x 2
            symmetric positive semi-definite, or a radius that is negative or not finite.
    """
    c = np.asarray(center, dtype=float)
    cov = np.asarray(covariance, dtype=float)
    if c.shape != (2,) or cov.shape != (2, 2) or not (np.isfinite(c).all() and np.isfinite(cov).all()):
        raise ValueError(f"need a finite 2-vector centre and 2 x 2 covariance, got {c!r} and {cov!r}")
    if not (math.isfinite(radius) and radius >= 0.0):
        raise ValueError(f"radius {radius!r} must be finite and >= 0")
    if abs(cov[0, 1] - cov[1, 0]) > 1e-12 * max(1e-300, float(np.abs(cov).max())):
        raise ValueError(f"covariance {cov!r} is not symmetric")
    w, v = np.linalg.eigh(cov)
    if w.min() < -1e-12 * max(1e-300, float(w.max())):
        raise ValueError(f"covariance {cov!r} is not positive semi-definite (eigenvalues {w})")
    axes = v * (radius * np.sqrt(np.clip(w, 0.0, None)))  # columns: the semi-axes
    theta = np.linspace(0.0, 2.0 * math.pi, ELLIPSE_POINTS, endpoint=False)
    boundary = c[:, None] + axes @ np.vstack([np.cos(theta), np.sin(theta)])
    r = np.hypot(boundary[0], boundary[1])
    # the origin lies inside where its coordinates on the semi-axes have norm <= 1
    inside = False
    if w.min() > 0.0:
        u = np.linalg.solve(axes, -c)
        inside = bool(u @ u <= 1.0)
    elif not c.any():
        inside = True
    return (0.0 if inside else float(r.min())), float(r.max())


def force_change(drag_managed: np.ndarray, lift_managed: np.ndarray, drag_unmanaged: np.ndarray,
                 lift_unmanaged: np.ndarray, bar: float = 0.03) -> ForceChange:
    """The mean-force change of n complete pairs (module docstring): arrays of each pair's mean drag
    and lift coefficients (stroke frame), aligned by pair. Fewer than 3 pairs give the point estimate
    with an infinite ellipse ("undecided").

    Raises:
        ValueError: for arrays of unequal length or not finite, a zero mean unmanaged force, or a
            bar that is not > 0.
    """
    arms = [np.asarray(a, dtype=float).ravel() for a in (drag_managed, lift_managed, drag_unmanaged, lift_unmanaged)]
    if len({a.size for a in arms}) != 1:
        raise ValueError("drag and lift of both arms need one value per pair (arrays of equal length), got "
                         f"{[a.size for a in arms]}")
    x = np.column_stack(arms)  # per pair: drag managed, lift managed, drag unmanaged, lift unmanaged
    if not np.isfinite(x).all():
        raise ValueError("the pairs' mean coefficients must be finite (a diverged run belongs out of the pairs)")
    if not (math.isfinite(bar) and bar > 0.0):
        raise ValueError(f"bar {bar!r} must be > 0")
    n = len(x)
    if n == 0:
        raise ValueError("no complete pair")
    mean = x.mean(axis=0)
    f_m, f_u = mean[:2], mean[2:]
    size = float(np.hypot(*f_u))
    if size == 0.0:
        raise ValueError("the unmanaged mean force is zero: no relative change")
    diff = f_m - f_u
    delta = diff / size
    norm = float(np.hypot(*delta))
    if n < 3:
        return ForceChange(n, tuple(f_m), tuple(f_u), tuple(delta), norm, np.full((2, 2), math.inf), math.nan,
                           0.0, math.inf, "undecided", bar)
    # d delta / d (f_m, f_u): [I / |f_u|, -I / |f_u| - diff f_u^T / |f_u|^3]
    jac = np.hstack([np.eye(2) / size, -np.eye(2) / size - np.outer(diff, f_u) / size**3])
    cov = jac @ (np.cov(x.T) / n) @ jac.T
    cov = 0.5 * (cov + cov.T)
    radius = hotelling_radius95(n)
    nearest, farthest = ellipse_norm_range(delta, cov, radius)
    verdict = "pass" if farthest < bar else "fail" if nearest > bar else "undecided"
    return ForceChange(n, tuple(f_m), tuple(f_u), tuple(delta), norm, cov, radius, nearest, farthest, verdict, bar)
