"""Wing planforms and their division into strips.

Wing frame (DESIGN 3): origin at the hinge, x along the span to the tip, y along the chord toward the
leading edge, the pitch axis is the line y = 0. A planform is a closed outline polygon in the (x, y)
plane of that frame (metres), spanning x in [x_root, R] with R the wing length from the hinge.

Moments follow Ellington (1984, part II): r_k = (int c(x) x^k dx / S)^(1/k) with c(x) the chord at
span station x (normal to the span axis), non-dimensionalised by R. The beta-distribution planform
(``Planform.beta``) is built from r2_hat alone through Ellington's relations
(``reference/insect_data.md`` section 4).

Strips: ``kind="radial"`` divides the wing into annuli about the hinge (radial chords, seed
Figure 2): each strip's chord is an arc of constant distance from the hinge, so a stroke rotation
gives it no spanwise velocity. ``kind="straight"`` cuts slabs normal to the span. Every strip
carries its exact area and area moments, so sums over strips reproduce the planform's moments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

__all__ = ["Planform", "Strips", "ellington_r1_from_r2", "beta_parameters"]

_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)


def ellington_r1_from_r2(r2_hat: float) -> float:
    """Ellington's empirical inverse relation r1_hat = (r2_hat / 0.929)^(1/0.732)."""
    return (r2_hat / 0.929) ** (1.0 / 0.732)


def beta_parameters(r1_hat: float, r2_hat: float) -> tuple[float, float]:
    """Beta-density exponents (p, q) with first moment r1_hat and second moment r2_hat^2."""
    k = r1_hat * (1.0 - r1_hat) / (r2_hat**2 - r1_hat**2) - 1.0
    if not (k > 0.0):
        raise ValueError(f"no beta chord distribution has r1_hat = {r1_hat:.4f}, r2_hat = {r2_hat:.4f}")
    return r1_hat * k, (1.0 - r1_hat) * k


@dataclass(frozen=True)
class Strips:
    """Strips of one wing, arrays of shape (n,) or (n, 3); points in the wing frame (m).

    Attributes:
        kind: "radial" or "straight".
        edges: (n+1,) strip boundaries: radius from the hinge (radial) or span station (straight), m.
        radius: representative radius sqrt(int r^2 dA / A), m (the radius at which a strip's
            dynamic pressure from a stroke rotation equals its mean).
        width: strip width, m.
        area: exact strip area, m^2.
        chord: mean chord area / width, m.
        pitch_axis: fraction of the chord from the leading edge at which the pitch axis crosses it.
        moments: (n, 4) exact int r^k dA over the strip, k = 0..3 (r as in ``edges``), m^(2+k).
        axis_point, quarter_chord_point, mid_chord_point, leading_edge_point, trailing_edge_point:
            (n, 3) points of the strip's representative chord in the wing frame, m.
    """

    kind: str
    edges: np.ndarray
    radius: np.ndarray
    width: np.ndarray
    area: np.ndarray
    chord: np.ndarray
    pitch_axis: np.ndarray
    moments: np.ndarray
    axis_point: np.ndarray
    quarter_chord_point: np.ndarray
    mid_chord_point: np.ndarray
    leading_edge_point: np.ndarray
    trailing_edge_point: np.ndarray

    @property
    def n(self) -> int:
        return int(self.radius.size)

    def chord_point(self, fraction_from_le: np.ndarray | float) -> np.ndarray:
        """(n, 3) wing-frame points at a fraction of each strip's chord from its leading edge."""
        f = np.broadcast_to(np.asarray(fraction_from_le, dtype=float), self.radius.shape)
        arc_from_axis = (self.pitch_axis - f) * self.chord  # positive toward the leading edge
        if self.kind == "straight":
            return np.stack([self.radius, arc_from_axis, np.zeros_like(f)], axis=1)
        ang = arc_from_axis / self.radius
        return np.stack([self.radius * np.cos(ang), self.radius * np.sin(ang), np.zeros_like(f)], axis=1)


#: strip sets by (outline, beta, n, kind, spacing); see :meth:`Planform.strips`
_STRIP_MEMO: dict = {}


class Planform:
    """A wing outline in the wing frame, with its area, moments and strips.

    Args:
        outline: (N, 2) polygon vertices (x span, y toward the leading edge), m, either orientation;
            each line x = const must cut it in one interval (checked).
        name: label for messages and plots.
        chord_function: optional exact straight-chord function c(x) (m) used for moments; the
            polygon is used otherwise.
        beta: optional (p, q, mean_chord) of an exact beta chord distribution, for exact strip moments.
        pitch_axis_fraction: nominal pitch-axis position as a fraction of chord from the leading edge
            (informative; the outline's y = 0 line is the pitch axis).
    """

    def __init__(self, outline, name: str = "wing", *, beta=None, pitch_axis_fraction: float | None = None):
        pts = np.asarray(outline, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
            raise ValueError(f"outline must be an (N >= 3, 2) array of (x, y) points, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("outline contains NaN or infinite coordinates")
        if np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]
        if _signed_area(pts) < 0:
            pts = pts[::-1]
        area = _signed_area(pts)
        if area <= 0:
            raise ValueError("outline encloses no area")
        if pts[:, 0].min() < -1e-12:
            raise ValueError(f"outline reaches x = {pts[:, 0].min():.4g} m < 0: "
                             "the wing must lie outboard of the hinge")
        self.outline = np.ascontiguousarray(pts)
        self.name = name
        self._beta = beta
        self.pitch_axis_fraction = pitch_axis_fraction
        self.length = float(pts[:, 0].max())
        self.root = float(pts[:, 0].min())
        self._check_span_monotone()

    # ----------------------------------------------------------------------------------- builders
    @classmethod
    def beta(
        cls,
        length: float,
        aspect_ratio: float,
        r2_hat: float,
        pitch_axis_fraction: float = 0.25,
        r1_hat: float | None = None,
        n_outline: int = 801,
        name: str = "beta",
    ) -> "Planform":
        """Ellington beta-distribution wing: c(x) = (R/AR) c_hat(x/R), c_hat a beta(p, q) density.

        length R (m) from the hinge to the tip; aspect_ratio = R^2 / S of one wing; r2_hat in
        [0.4, 0.7]; r1_hat from Ellington's relation unless given; the leading edge lies
        ``pitch_axis_fraction`` of the local chord ahead of the pitch axis.
        """
        _positive("length", length)
        _positive("aspect_ratio", aspect_ratio)
        if not (0.4 <= r2_hat <= 0.7):
            raise ValueError(f"r2_hat = {r2_hat!r} is outside the allowed range [0.4, 0.7]")
        if not (0.0 <= pitch_axis_fraction <= 1.0):
            raise ValueError(f"pitch_axis_fraction = {pitch_axis_fraction!r} is outside [0, 1]")
        r1 = ellington_r1_from_r2(r2_hat) if r1_hat is None else float(r1_hat)
        p, q = beta_parameters(r1, r2_hat)
        mean_chord = length / aspect_ratio
        # nodes clustered at both ends, where the beta chord has infinite slope
        s = 0.5 * (1.0 - np.cos(np.linspace(0.0, math.pi, n_outline)))
        chord = mean_chord * _beta_density(s, p, q)
        x = s * length
        le = np.stack([x, pitch_axis_fraction * chord], axis=1)
        te = np.stack([x, -(1.0 - pitch_axis_fraction) * chord], axis=1)[::-1]
        outline = np.concatenate([le, te[1:-1]])
        obj = cls(outline, name=name, beta=(p, q, mean_chord), pitch_axis_fraction=pitch_axis_fraction)
        obj.r1_target, obj.r2_target = r1, float(r2_hat)
        return obj

    @classmethod
    def rectangle(cls, length: float, chord: float, pitch_axis_fraction: float = 0.25, root: float = 0.0):
        """Rectangular wing from x = root to x = length (m) of constant chord (m)."""
        _positive("length", length)
        _positive("chord", chord)
        le, te = pitch_axis_fraction * chord, -(1.0 - pitch_axis_fraction) * chord
        return cls([[root, te], [length, te], [length, le], [root, le]], name="rectangle",
                   pitch_axis_fraction=pitch_axis_fraction)

    @classmethod
    def semi_ellipse(cls, length: float, root_chord: float, pitch_axis_fraction: float = 0.25, n: int = 4001):
        """Chord c(x) = c0 sqrt(1 - (x/R)^2), straight root at the hinge (a quarter-ellipse LE and TE)."""
        _positive("length", length)
        _positive("root_chord", root_chord)
        t = np.linspace(0.0, math.pi / 2, n)
        x = length * np.sin(t)
        c = root_chord * np.cos(t)
        le = np.stack([x, pitch_axis_fraction * c], axis=1)
        te = np.stack([x, -(1.0 - pitch_axis_fraction) * c], axis=1)[::-1]
        return cls(np.concatenate([le, te[1:]]), name="semi_ellipse", pitch_axis_fraction=pitch_axis_fraction)

    # ----------------------------------------------------------------------------------- geometry
    @property
    def area(self) -> float:
        """Area S of one wing, m^2."""
        if self._beta is not None:
            return self._beta[2] * self.length
        return float(_poly_moment(self.outline, 0, 0))

    @property
    def aspect_ratio(self) -> float:
        return self.length**2 / self.area

    @property
    def mean_chord(self) -> float:
        return self.area / self.length

    def span_moment(self, k: int) -> float:
        """int c(x) x^k dx = int x^k dA over the wing, m^(2+k)."""
        if self._beta is not None:
            p, q, cbar = self._beta
            return cbar * self.length ** (k + 1) * special.beta(p + k, q) / special.beta(p, q)
        return float(_poly_moment(self.outline, k, 0))

    def r_hat(self, k: int) -> float:
        """Ellington's non-dimensional radius of the k-th moment of area, (int c x^k dx / S)^(1/k) / R."""
        return (self.span_moment(k) / self.area) ** (1.0 / k) / self.length

    @property
    def r1_hat(self) -> float:
        return self.r_hat(1)

    @property
    def r2_hat(self) -> float:
        return self.r_hat(2)

    @property
    def r3_hat(self) -> float:
        return self.r_hat(3)

    def chord(self, x) -> np.ndarray:
        """Straight chord c(x) at span stations x (m), m."""
        lo, hi = self._span_interval(np.atleast_1d(np.asarray(x, dtype=float)))
        return np.reshape(hi - lo, np.shape(x))

    def thin_plate_inertia(self, mass: float, thickness: float = 2e-4) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (3,) and inertia tensor (3, 3) about it, wing frame, for a uniform plate.

        mass in kg; the plate's mid-plane is z = 0 and its thickness (m) adds m h^2 / 12 to the two
        in-plane axes; SI units (m, kg m^2).
        """
        _positive("mass", mass)
        a = _poly_moment(self.outline, 0, 0)
        rho = mass / a
        mx, my = _poly_moment(self.outline, 1, 0), _poly_moment(self.outline, 0, 1)
        xx, yy = _poly_moment(self.outline, 2, 0), _poly_moment(self.outline, 0, 2)
        xy = _poly_moment(self.outline, 1, 1)
        cx, cy = mx / a, my / a
        sxx = rho * (xx - a * cx * cx)
        syy = rho * (yy - a * cy * cy)
        sxy = rho * (xy - a * cx * cy)
        h2 = mass * thickness**2 / 12.0
        inertia = np.array([[syy + h2, -sxy, 0.0], [-sxy, sxx + h2, 0.0], [0.0, 0.0, sxx + syy]])
        return np.array([cx, cy, 0.0]), inertia

    # ----------------------------------------------------------------------------------- strips
    def strips(self, n: int, kind: str = "radial", spacing: str = "uniform") -> Strips:
        """Divide the wing into n strips between its root and tip.

        kind: "radial" (annuli about the hinge; default) or "straight" (slabs normal to the span);
        spacing: "uniform" or "cosine" (finer at root and tip).

        A strip set takes a few tenths of a second to build (exact moments of the polygon), so it is
        memoised per outline in the process; its arrays are read-only (copy to change them).
        """
        if int(n) != n or n < 1:
            raise ValueError(f"number of strips n = {n!r} must be a positive integer")
        n = int(n)
        if kind not in ("radial", "straight"):
            raise ValueError(f"strip kind = {kind!r}; allowed: 'radial', 'straight'")
        if spacing not in ("uniform", "cosine"):
            raise ValueError(f"strip spacing = {spacing!r}; allowed: 'uniform', 'cosine'")
        key = (self.outline.shape, self.outline.tobytes(), repr(self._beta), n, kind, spacing)
        memo = _STRIP_MEMO.get(key)
        if memo is None:
            memo = self._build_strips(n, kind, spacing)
            for value in vars(memo).values():
                if isinstance(value, np.ndarray):
                    value.flags.writeable = False
            if len(_STRIP_MEMO) >= 64:
                _STRIP_MEMO.pop(next(iter(_STRIP_MEMO)))
            _STRIP_MEMO[key] = memo
        return memo

    def _build_strips(self, n: int, kind: str, spacing: str) -> Strips:
        if kind == "straight":
            lo, hi = self.root, self.length
        else:
            lo, hi = _distance_to_outline(self.outline), float(np.hypot(*self.outline.T).max())
        s = np.linspace(0.0, 1.0, n + 1)
        if spacing == "cosine":
            s = 0.5 * (1.0 - np.cos(math.pi * s))
        edges = lo + (hi - lo) * s
        moments = np.zeros((n, 4))
        for i in range(n):
            moments[i] = self._strip_moments(edges[i], edges[i + 1], kind)
        area = moments[:, 0]
        if np.any(area <= 0.0):
            raise ValueError("a strip has no area: the outline has a gap along the span")
        width = np.diff(edges)
        radius = np.sqrt(moments[:, 2] / area)
        chord = area / width
        if kind == "straight":
            lo_y, hi_y = self._span_interval(radius)
        else:
            lo_a, hi_a, _ = self._arc_interval(radius)
            lo_y, hi_y = lo_a * radius, hi_a * radius
        # representative chord: the local one at the strip radius, scaled to the strip's mean chord
        local = hi_y - lo_y
        pitch_axis = np.where(local > 0, hi_y / np.where(local > 0, local, 1.0), 0.5)
        strips = Strips(
            kind=kind, edges=edges, radius=radius, width=width, area=area, chord=chord,
            pitch_axis=pitch_axis, moments=moments,
            axis_point=np.zeros((n, 3)), quarter_chord_point=np.zeros((n, 3)), mid_chord_point=np.zeros((n, 3)),
            leading_edge_point=np.zeros((n, 3)), trailing_edge_point=np.zeros((n, 3)),
        )
        for name, frac in (("axis_point", pitch_axis), ("quarter_chord_point", 0.25), ("mid_chord_point", 0.5),
                           ("leading_edge_point", 0.0), ("trailing_edge_point", 1.0)):
            getattr(strips, name)[:] = strips.chord_point(frac)
        return strips

    # ----------------------------------------------------------------------------------- internals
    def _check_span_monotone(self) -> None:
        xs = np.linspace(self.root, self.length, 257)[1:-1]
        for x in xs:
            if len(_vertical_crossings(self.outline, x)) > 2:
                raise ValueError(
                    f"outline '{self.name}' is cut more than twice by the line x = {x:.4g} m: "
                    "each span station must have one chord"
                )

    def _span_interval(self, x: np.ndarray):
        lo = np.zeros(x.shape)
        hi = np.zeros(x.shape)
        for i, xi in enumerate(x):
            ys = _vertical_crossings(self.outline, xi)
            if len(ys) >= 2:
                lo[i], hi[i] = min(ys), max(ys)
        return lo, hi

    def _arc_interval(self, rho: np.ndarray):
        """The wing on circles of radius rho about the hinge (vectorised over radii).

        Returns (lo, hi, total): the angular interval (rad, from the x axis toward +y) of the longest
        piece of the circle inside the wing, and the total inside angle of all pieces (a circle near
        the tip corners of a square-tipped wing can cut it twice).
        """
        rho = np.atleast_1d(np.asarray(rho, dtype=float))
        p0 = self.outline
        d = np.roll(p0, -1, axis=0) - p0
        a = np.sum(d * d, axis=1)[None, :]
        b = 2.0 * np.sum(p0 * d, axis=1)[None, :]
        c = np.sum(p0 * p0, axis=1)[None, :] - rho[:, None] ** 2
        disc = b * b - 4.0 * a * c
        ok = (disc > 0.0) & (a > 0.0)
        sq = np.sqrt(np.where(ok, disc, 0.0))
        cols = []
        for sgn in (-1.0, 1.0):
            t = (-b + sgn * sq) / (2.0 * np.where(a > 0.0, a, 1.0))
            sel = ok & (t >= 0.0) & (t < 1.0)
            px = p0[None, :, 0] + t * d[None, :, 0]
            py = p0[None, :, 1] + t * d[None, :, 1]
            cols.append(np.where(sel, np.arctan2(py, px), np.inf))
        ang = np.sort(np.concatenate(cols, axis=1), axis=1)
        count = np.sum(np.isfinite(ang), axis=1)
        npair = int(count.max() // 2) if count.size else 0
        ang = ang[:, : 2 * max(npair, 1)]
        ang = np.where(np.isfinite(ang), ang, 0.0)
        # the direction -x (angle pi) is outside a wing outboard of the hinge, so sorted crossings
        # alternate enter, leave, enter, leave ...
        pieces = ang[:, 1::2] - ang[:, 0::2]
        valid = (2 * np.arange(pieces.shape[1])[None, :] + 1) < count[:, None]
        pieces = np.where(valid, pieces, 0.0)
        total = pieces.sum(axis=1)
        best = np.argmax(pieces, axis=1)
        rows = np.arange(rho.size)
        lo = np.where(total > 0, ang[rows, 2 * best], 0.0)
        hi = np.where(total > 0, ang[rows, 2 * best + 1], 0.0)
        return lo, hi, total

    def _strip_moments(self, a: float, b: float, kind: str) -> np.ndarray:
        out = np.zeros(4)
        if kind == "straight":
            if self._beta is not None:
                p, q, cbar = self._beta
                R = self.length
                for k in range(4):
                    scale = cbar * R ** (k + 1) * special.beta(p + k, q) / special.beta(p, q)
                    out[k] = scale * (special.betainc(p + k, q, b / R) - special.betainc(p + k, q, a / R))
                return out
            clipped = _clip_slab(self.outline, a, b)
            if clipped.shape[0] >= 3:
                for k in range(4):
                    out[k] = _poly_moment(clipped, k, 0)
            return out
        # radial: int_a^b rho^k * (rho * dtheta(rho)) d rho by composite Gauss-Legendre (the arc
        # length is smooth between the radii of the outline's vertices; 32 panels make the
        # quadrature error negligible against the outline's own discretisation)
        panels = np.linspace(a, b, 33)
        lo, hi = panels[:-1, None], panels[1:, None]
        rho = (0.5 * (hi - lo) * _GL_X + 0.5 * (hi + lo)).ravel()
        w = (0.5 * (hi - lo) * _GL_W).ravel()
        arc = rho * self._arc_interval(rho)[2]
        for k in range(4):
            out[k] = float(np.sum(w * arc * rho**k))
        return out


# ---------------------------------------------------------------------------------------------
# polygon helpers (construction time only)
# ---------------------------------------------------------------------------------------------
def _positive(name: str, value: float) -> None:
    if not (math.isfinite(float(value)) and value > 0):
        raise ValueError(f"{name} = {value!r} must be a positive finite number")


def _beta_density(s, p, q):
    with np.errstate(divide="ignore", invalid="ignore"):
        d = s ** (p - 1.0) * (1.0 - s) ** (q - 1.0) / special.beta(p, q)
    return np.nan_to_num(d, nan=0.0, posinf=0.0)


def _signed_area(pts: np.ndarray) -> float:
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


_EDGE_X, _EDGE_W = np.polynomial.legendre.leggauss(5)


def _poly_moment(pts: np.ndarray, a: int, b: int) -> float:
    """int x^a y^b dA over a counter-clockwise polygon, by Green: closed integral of x^(a+1) y^b/(a+1) dy."""
    p0 = pts
    p1 = np.roll(pts, -1, axis=0)
    t = 0.5 * (_EDGE_X + 1.0)
    w = 0.5 * _EDGE_W
    x = p0[:, 0:1] + (p1[:, 0:1] - p0[:, 0:1]) * t
    y = p0[:, 1:2] + (p1[:, 1:2] - p0[:, 1:2]) * t
    dy = (p1[:, 1] - p0[:, 1])[:, None]
    return float(np.sum(w * x ** (a + 1) * y**b * dy) / (a + 1))


def _clip_half(pts: np.ndarray, x0: float, keep_greater: bool) -> np.ndarray:
    out = []
    n = len(pts)
    for i in range(n):
        p, q = pts[i], pts[(i + 1) % n]
        pin = p[0] >= x0 if keep_greater else p[0] <= x0
        qin = q[0] >= x0 if keep_greater else q[0] <= x0
        if pin:
            out.append(p)
        if pin != qin:
            t = (x0 - p[0]) / (q[0] - p[0])
            out.append(p + t * (q - p))
    return np.asarray(out) if out else np.zeros((0, 2))


def _clip_slab(pts: np.ndarray, a: float, b: float) -> np.ndarray:
    c = _clip_half(pts, a, True)
    return _clip_half(c, b, False) if len(c) else c


def _distance_to_outline(pts: np.ndarray) -> float:
    """Smallest distance from the hinge (origin) to the wing (0 when the hinge is on or inside it)."""
    d = np.roll(pts, -1, axis=0) - pts
    t = np.clip(-np.sum(pts * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0.0, 1.0)
    dist = float(np.hypot(*(pts + t[:, None] * d).T).min())
    crossings = _vertical_crossings(pts, 0.0)
    if len(crossings) >= 2 and min(crossings) <= 0.0 <= max(crossings):
        return 0.0
    return dist


def _vertical_crossings(pts: np.ndarray, x: float) -> list[float]:
    ys = []
    n = len(pts)
    for i in range(n):
        p, q = pts[i], pts[(i + 1) % n]
        if (p[0] <= x < q[0]) or (q[0] <= x < p[0]):
            t = (x - p[0]) / (q[0] - p[0])
            ys.append(p[1] + t * (q[1] - p[1]))
    return ys


