"""Wing kinematics: stroke phi, deviation theta and pitch psi of each wing as functions of time.

Angles are the wing-joint angles of the MJCF gimbal (DESIGN 3), in radians:

* stroke ``phi`` about the stroke-plane normal, positive forward (toward the head); the downstroke
  runs from the rearmost position (``phi_offset - Phi/2``) to the foremost (``phi_offset + Phi/2``);
* deviation ``theta`` out of the stroke plane, positive with the wing tip up;
* pitch ``psi`` about the wing's span axis, measured from the wing standing perpendicular to the
  stroke plane with its leading edge up; positive tilts the leading edge forward. On the downstroke
  the geometric angle of attack is ``90 deg - psi``, on the upstroke ``90 deg + psi``.

Left and right wings are mirror images, so one parameter set gives symmetric motion.

Every law is written in the wingbeat phase ``p`` (cycles; the simulator integrates ``p += f dt``), so a
frequency change never makes the angles jump; time derivatives follow as ``dq/dt = f dq/dp`` and
``d2q/dt2 = f^2 d2q/dp2``. The evaluation kernels are numba functions on flat arrays; the classes here
hold and validate the parameters.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numba import njit

__all__ = [
    "WingStroke",
    "Kinematics",
    "Harmonic",
    "MeasuredKinematics",
    "DEVIATION_MODES",
    "pitch_sharpness_for_rotation_duration",
]

#: deviation laws: name -> integer code used by the kernel
DEVIATION_MODES = {"none": 0, "oval": 1, "figure_eight": 2, "u_shape": 3}

# layout of one wing's row in the harmonic parameter array
I_STROKE_AMP, I_STROKE_OFF, I_STROKE_SHAPE, I_SPLIT = 0, 1, 2, 3
I_PITCH_AMP, I_PITCH_SHARP, I_PITCH_PHASE, I_PITCH_OFF = 4, 5, 6, 7
I_DEV_AMP, I_DEV_MODE, I_DEV_PHASE, I_DEV_OFF = 8, 9, 10, 11
N_PARAMS = 12

KERNEL_HARMONIC = 0
KERNEL_FOURIER = 1


# ----------------------------------------------------------------------------------------------
# numba kernels
# ----------------------------------------------------------------------------------------------
@njit(cache=True, fastmath=False)
def _stroke_shape(x: float, k: float) -> tuple:
    """g(x) = asin(k cos x)/asin(k) (cos x for k -> 0) and its first two derivatives in x."""
    if k < 1e-6:
        return math.cos(x), -math.sin(x), -math.cos(x)
    a = math.asin(k)
    u = k * math.cos(x)
    du = -k * math.sin(x)
    w = 1.0 - u * u
    sw = math.sqrt(w)
    g = math.asin(u) / a
    dg = du / (a * sw)
    ddg = (-u / sw + du * du * u / (w * sw)) / a
    return g, dg, ddg


@njit(cache=True, fastmath=False)
def _warped_phase(p: float, split: float) -> tuple:
    """Split-cycle phase angle x in [0, 2 pi) (downstroke [0, pi)) and dx/dp, for phase p in cycles."""
    frac = p - math.floor(p)
    if frac < split:
        rate = math.pi / split
        return frac * rate, rate, True
    rate = math.pi / (1.0 - split)
    return math.pi + (frac - split) * rate, rate, False


@njit(cache=True, fastmath=False)
def harmonic_eval(params, p, freq, phi_latch, q, qd, qdd):
    """Evaluate the harmonic law for both wings.

    params: (2, N_PARAMS) per-wing parameters (radians, fractions); p: wingbeat phase in cycles;
    freq: flapping frequency in Hz; phi_latch: (2, 2) stroke angle at the start and the end of each
    wing's current half-stroke in rad, latched at its last reversal (NaN: the nominal extremes from
    params); q, qd, qdd: (2, 3) outputs [phi, theta, psi] in rad, rad/s, rad/s^2.
    """
    for w in range(2):
        pr = params[w]
        x, xr, down = _warped_phase(p, pr[I_SPLIT])
        # stroke: half-cosine-like sweep from the latched start to this half-stroke's target extreme
        half = 0.5 * pr[I_STROKE_AMP]
        if down:
            target = pr[I_STROKE_OFF] + half
            start = pr[I_STROKE_OFF] - half
            g, dg, ddg = _stroke_shape(x, pr[I_STROKE_SHAPE])
        else:
            target = pr[I_STROKE_OFF] - half
            start = pr[I_STROKE_OFF] + half
            g, dg, ddg = _stroke_shape(x, pr[I_STROKE_SHAPE])
            g, dg, ddg = -g, -dg, -ddg
        if not math.isnan(phi_latch[w, 0]):
            start = phi_latch[w, 0]
            target = phi_latch[w, 1]
        span = target - start
        q[w, 0] = start + 0.5 * span * (1.0 - g)
        qd[w, 0] = -0.5 * span * dg * xr * freq
        qdd[w, 0] = -0.5 * span * ddg * xr * xr * freq * freq
        # deviation
        mode = int(pr[I_DEV_MODE] + 0.5)
        amp = pr[I_DEV_AMP]
        ph = pr[I_DEV_PHASE]
        if mode == 0 or amp == 0.0:
            d0, d1, d2 = 0.0, 0.0, 0.0
        elif mode == 1:
            d0 = amp * math.sin(x + ph)
            d1 = amp * math.cos(x + ph)
            d2 = -d0
        elif mode == 2:
            d0 = amp * math.sin(2.0 * x + ph)
            d1 = 2.0 * amp * math.cos(2.0 * x + ph)
            d2 = -4.0 * d0
        else:
            d0 = amp * math.cos(2.0 * x + ph)
            d1 = -2.0 * amp * math.sin(2.0 * x + ph)
            d2 = -4.0 * d0
        q[w, 1] = pr[I_DEV_OFF] + d0
        qd[w, 1] = d1 * xr * freq
        qdd[w, 1] = d2 * xr * xr * freq * freq
        # pitch: Berman & Wang tanh law; the phase advance shifts the flip before the reversal
        c = pr[I_PITCH_SHARP]
        s = math.sin(x + pr[I_PITCH_PHASE])
        co = math.cos(x + pr[I_PITCH_PHASE])
        tc = math.tanh(c)
        v = c * s
        th = math.tanh(v)
        sech2 = 1.0 - th * th
        a = pr[I_PITCH_AMP] / tc
        q[w, 2] = pr[I_PITCH_OFF] + a * th
        d1 = a * sech2 * c * co
        d2 = a * (-2.0 * th * sech2 * c * c * co * co - sech2 * c * s)
        qd[w, 2] = d1 * xr * freq
        qdd[w, 2] = d2 * xr * xr * freq * freq


@njit(cache=True, fastmath=False)
def fourier_eval(coef, p, freq, q, qd, qdd):
    """Evaluate a Fourier series in the phase p (cycles) for both wings.

    coef: (2, 3, 2N+1) = [a0, a1, b1, a2, b2, ...] in rad; outputs (2, 3) in rad, rad/s, rad/s^2.
    """
    nh = (coef.shape[2] - 1) // 2
    w0 = 2.0 * math.pi * freq
    for w in range(2):
        for j in range(3):
            v = coef[w, j, 0]
            dv = 0.0
            ddv = 0.0
            for k in range(1, nh + 1):
                ang = 2.0 * math.pi * k * p
                ck = math.cos(ang)
                sk = math.sin(ang)
                a = coef[w, j, 2 * k - 1]
                b = coef[w, j, 2 * k]
                v += a * ck + b * sk
                dv += k * w0 * (-a * sk + b * ck)
                ddv += -(k * w0) ** 2 * (a * ck + b * sk)
            q[w, j] = v
            qd[w, j] = dv
            qdd[w, j] = ddv


# ----------------------------------------------------------------------------------------------
# parameter objects
# ----------------------------------------------------------------------------------------------
def _check(name: str, value: float, lo: float, hi: float, *, lo_open: bool = False, unit: str = "") -> float:
    value = float(value)
    lo_ok = value > lo if lo_open else value >= lo
    if not (math.isfinite(value) and lo_ok and value <= hi):
        bracket = "(" if lo_open else "["
        raise ValueError(f"{name} = {value!r}{unit} is outside the allowed range {bracket}{lo}, {hi}]{unit}")
    return value


def pitch_sharpness_for_rotation_duration(duration: float) -> float:
    """Berman & Wang sharpness C whose flip lasts ``duration`` of a cycle.

    The flip is the time during which |psi - psi_offset| < 0.9 psi_amplitude (one flip per reversal);
    allowed durations are (0, 0.356]: C -> 0 (sinusoidal pitch) gives 0.3564 of a cycle per flip.
    """
    duration = _check("rotation_duration", duration, 0.0, 0.356, lo_open=True, unit=" cycles")
    from scipy.optimize import brentq

    return float(brentq(lambda c: _rotation_duration(c) - duration, 1e-4, 200.0, xtol=1e-10))


def _rotation_duration(c: float) -> float:
    level = math.atanh(0.9 * math.tanh(c)) / c
    return 2.0 * math.asin(min(level, 1.0)) / (2.0 * math.pi)


@dataclass(frozen=True)
class WingStroke:
    """Harmonic wingbeat of one wing (SI: radians, fractions of a cycle).

    Attributes:
        stroke_amplitude: peak-to-peak stroke angle Phi, rad, in (0, pi].
        stroke_offset: mean stroke angle, rad, in [-pi/3, pi/3]; positive forward.
        stroke_shape: Berman & Wang K in [0, 0.99]: 0 sinusoidal, -> 1 triangular (constant speed).
        split_cycle: downstroke fraction of the period, in [0.1, 0.9] (0.5 symmetric).
        pitch_amplitude: pitch from vertical at mid-stroke, rad, in [0, pi/2]; the mid-stroke angle
            of attack is pi/2 - pitch_amplitude.
        pitch_sharpness: Berman & Wang C in (0, 50]: small is sinusoidal, large is a quick flip.
        pitch_phase: rotation timing, rad of the (split-cycle) phase, in [-pi, pi]; > 0 advanced
            (the wing flips before stroke reversal), 0 symmetric, < 0 delayed.
        pitch_offset: constant pitch bias, rad, in [-pi/4, pi/4].
        deviation_amplitude: rad, in [0, pi/4].
        deviation_mode: "none", "oval" (once per cycle), "figure_eight", "u_shape" (twice per cycle).
        deviation_phase: rad, in [-pi, pi].
        deviation_offset: rad, in [-pi/4, pi/4]; positive tip up.
    """

    stroke_amplitude: float = math.radians(140.0)
    stroke_offset: float = 0.0
    stroke_shape: float = 0.0
    split_cycle: float = 0.5
    pitch_amplitude: float = math.radians(45.0)
    pitch_sharpness: float = 3.0
    pitch_phase: float = 0.0
    pitch_offset: float = 0.0
    deviation_amplitude: float = 0.0
    deviation_mode: str = "none"
    deviation_phase: float = 0.0
    deviation_offset: float = 0.0

    def __post_init__(self) -> None:
        deg = " rad"
        _check("stroke_amplitude", self.stroke_amplitude, 0.0, math.pi, lo_open=True, unit=deg)
        _check("stroke_offset", self.stroke_offset, -math.pi / 3, math.pi / 3, unit=deg)
        _check("stroke_shape", self.stroke_shape, 0.0, 0.99)
        _check("split_cycle", self.split_cycle, 0.1, 0.9)
        _check("pitch_amplitude", self.pitch_amplitude, 0.0, math.pi / 2, unit=deg)
        _check("pitch_sharpness", self.pitch_sharpness, 0.0, 50.0, lo_open=True)
        _check("pitch_phase", self.pitch_phase, -math.pi, math.pi, unit=deg)
        _check("pitch_offset", self.pitch_offset, -math.pi / 4, math.pi / 4, unit=deg)
        _check("deviation_amplitude", self.deviation_amplitude, 0.0, math.pi / 4, unit=deg)
        _check("deviation_phase", self.deviation_phase, -math.pi, math.pi, unit=deg)
        _check("deviation_offset", self.deviation_offset, -math.pi / 4, math.pi / 4, unit=deg)
        if self.deviation_mode not in DEVIATION_MODES:
            raise ValueError(f"deviation_mode = {self.deviation_mode!r}; allowed: {sorted(DEVIATION_MODES)}")
        reach = abs(self.stroke_offset) + 0.5 * self.stroke_amplitude
        if reach > math.radians(120.0):
            raise ValueError(
                f"stroke_offset + stroke_amplitude/2 = {math.degrees(reach):.1f} deg exceeds the stroke "
                "joint's reach of 120 deg"
            )

    def as_row(self) -> np.ndarray:
        row = np.zeros(N_PARAMS)
        row[I_STROKE_AMP] = self.stroke_amplitude
        row[I_STROKE_OFF] = self.stroke_offset
        row[I_STROKE_SHAPE] = self.stroke_shape
        row[I_SPLIT] = self.split_cycle
        row[I_PITCH_AMP] = self.pitch_amplitude
        row[I_PITCH_SHARP] = self.pitch_sharpness
        row[I_PITCH_PHASE] = self.pitch_phase
        row[I_PITCH_OFF] = self.pitch_offset
        row[I_DEV_AMP] = self.deviation_amplitude
        row[I_DEV_MODE] = DEVIATION_MODES[self.deviation_mode]
        row[I_DEV_PHASE] = self.deviation_phase
        row[I_DEV_OFF] = self.deviation_offset
        return row

    @staticmethod
    def from_row(row: np.ndarray) -> "WingStroke":
        modes = {v: k for k, v in DEVIATION_MODES.items()}
        return WingStroke(
            stroke_amplitude=float(row[I_STROKE_AMP]),
            stroke_offset=float(row[I_STROKE_OFF]),
            stroke_shape=float(row[I_STROKE_SHAPE]),
            split_cycle=float(row[I_SPLIT]),
            pitch_amplitude=float(row[I_PITCH_AMP]),
            pitch_sharpness=float(row[I_PITCH_SHARP]),
            pitch_phase=float(row[I_PITCH_PHASE]),
            pitch_offset=float(row[I_PITCH_OFF]),
            deviation_amplitude=float(row[I_DEV_AMP]),
            deviation_mode=modes[int(round(row[I_DEV_MODE]))],
            deviation_phase=float(row[I_DEV_PHASE]),
            deviation_offset=float(row[I_DEV_OFF]),
        )

    @property
    def rotation_duration(self) -> float:
        """Duration of one flip as a fraction of the cycle (|psi - offset| < 0.9 amplitude)."""
        return _rotation_duration(self.pitch_sharpness)


class Kinematics:
    """Base class: a wingbeat law for both wings evaluated by a numba kernel.

    Attributes:
        frequency: flapping frequency f, Hz (> 0).
        stroke_plane_angle: beta, rad: the stroke plane is the body frame pitched by beta about body
            y (positive tilts the stroke-plane normal forward). Applied to the wing mounts by the
            simulator.
    """

    kernel: int = -1

    def __init__(self, frequency: float, stroke_plane_angle: float = 0.0) -> None:
        self.frequency = _check("frequency", frequency, 0.0, 1000.0, lo_open=True, unit=" Hz")
        self.stroke_plane_angle = _check(
            "stroke_plane_angle", stroke_plane_angle, -math.pi / 2, math.pi / 2, unit=" rad"
        )

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def evaluate(self, p: float, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, phi_latch=None) -> None:
        """Write angles, rates and accelerations (2, 3) at phase p (cycles) into q, qd, qdd.

        phi_latch: optional (2, 2) latched stroke start and end of the current half-strokes (rad)."""
        raise NotImplementedError

    def angles(self, t):
        """Joint angles and derivatives at time(s) t (s) for constant frequency, starting at phase 0.

        Returns (q, qd, qdd), each of shape t.shape + (2, 3): [left, right] x [phi, theta, psi] in rad,
        rad/s and rad/s^2.
        """
        t_arr = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.zeros((3, t_arr.size, 2, 3))
        for i, ti in enumerate(t_arr):
            self.evaluate(ti * self.frequency, out[0, i], out[1, i], out[2, i])
        shape = np.shape(t) + (2, 3)
        return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)


class Harmonic(Kinematics):
    """Harmonic wingbeat (Berman & Wang 2007 shapes) with per-wing differences.

    Args:
        frequency: Hz, in (0, 1000].
        stroke_amplitude_deg: peak-to-peak stroke Phi, deg, in (0, 180].
        stroke_offset_deg: mean stroke angle, deg, positive forward.
        stroke_shape: K in [0, 0.99]; 0 sinusoid, near 1 triangular.
        split_cycle: downstroke fraction in [0.1, 0.9].
        pitch_amplitude_deg: pitch from vertical at mid-stroke, deg (mid-stroke angle of attack is
            90 deg minus this).
        pitch_sharpness: Berman & Wang C; ignored when ``rotation_duration`` is given.
        rotation_duration: flip duration as a fraction of the cycle, (0, 0.356].
        pitch_advance: rotation timing as a fraction of the cycle, in [-0.5, 0.5]: > 0 advanced,
            0 symmetric, < 0 delayed.
        pitch_offset_deg, deviation_amplitude_deg, deviation_mode, deviation_phase_deg,
            deviation_offset_deg: see :class:`WingStroke` (degrees here).
        stroke_plane_deg: stroke-plane angle beta, deg.
        left, right: dicts of the same keyword names overriding the common values for one wing.
    """

    kernel = KERNEL_HARMONIC

    def __init__(
        self,
        frequency: float = 25.0,
        stroke_plane_deg: float = 0.0,
        left: dict | None = None,
        right: dict | None = None,
        **common,
    ) -> None:
        super().__init__(frequency, math.radians(_finite("stroke_plane_deg", stroke_plane_deg)))
        wings = []
        for side, over in (("left", left), ("right", right)):
            kw = dict(common)
            kw.update(over or {})
            try:
                wings.append(_wing_from_kwargs(kw))
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{side} wing: {exc}") from None
        self.params = np.ascontiguousarray(np.stack([w.as_row() for w in wings]))

    @classmethod
    def from_wings(cls, frequency: float, left: WingStroke, right: WingStroke, stroke_plane_angle: float = 0.0):
        obj = cls.__new__(cls)
        Kinematics.__init__(obj, frequency, stroke_plane_angle)
        obj.params = np.ascontiguousarray(np.stack([left.as_row(), right.as_row()]))
        return obj

    @property
    def left(self) -> WingStroke:
        return WingStroke.from_row(self.params[0])

    @property
    def right(self) -> WingStroke:
        return WingStroke.from_row(self.params[1])

    def replace(self, frequency: float | None = None, **changes) -> "Harmonic":
        """A copy with WingStroke fields (SI) changed on both wings, e.g. ``replace(stroke_offset=0.1)``."""
        return Harmonic.from_wings(
            self.frequency if frequency is None else frequency,
            replace(self.left, **changes),
            replace(self.right, **changes),
            self.stroke_plane_angle,
        )

    def evaluate(self, p, q, qd, qdd, phi_latch=None) -> None:
        latch = _NAN22 if phi_latch is None else phi_latch
        harmonic_eval(self.params, float(p), self.frequency, latch, q, qd, qdd)


_NAN22 = np.full((2, 2), np.nan)

_DEG_KEYS = {
    "stroke_amplitude_deg": "stroke_amplitude",
    "stroke_offset_deg": "stroke_offset",
    "pitch_amplitude_deg": "pitch_amplitude",
    "pitch_offset_deg": "pitch_offset",
    "deviation_amplitude_deg": "deviation_amplitude",
    "deviation_phase_deg": "deviation_phase",
    "deviation_offset_deg": "deviation_offset",
}
_PLAIN_KEYS = {"stroke_shape", "split_cycle", "pitch_sharpness", "deviation_mode"}


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r} must be a finite number")
    return value


def _wing_from_kwargs(kw: dict) -> WingStroke:
    out: dict = {}
    allowed = set(_DEG_KEYS) | _PLAIN_KEYS | {"pitch_advance", "rotation_duration"}
    unknown = set(kw) - allowed
    if unknown:
        raise ValueError(f"unknown kinematic parameter(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    for key, value in kw.items():
        if key in _DEG_KEYS:
            out[_DEG_KEYS[key]] = math.radians(_finite(key, value))
        elif key in ("stroke_shape", "split_cycle", "pitch_sharpness"):
            out[key] = _finite(key, value)
        elif key == "deviation_mode":
            out[key] = value
    if "stroke_amplitude" in out and out["stroke_amplitude"] > math.pi:
        raise ValueError(
            f"stroke_amplitude_deg = {math.degrees(out['stroke_amplitude']):g} is outside the allowed range (0, 180]"
        )
    if "pitch_advance" in kw:
        adv = _check("pitch_advance", kw["pitch_advance"], -0.5, 0.5, unit=" cycles")
        out["pitch_phase"] = 2.0 * math.pi * adv
    if "rotation_duration" in kw:
        out["pitch_sharpness"] = pitch_sharpness_for_rotation_duration(kw["rotation_duration"])
    return WingStroke(**out)


def fourier_fit(phase: np.ndarray, values: np.ndarray, n_harmonics: int) -> tuple[np.ndarray, float]:
    """Least-squares Fourier series in the phase (cycles) of each column of values (N, k).

    Returns (coefficients (2 n + 1, k) ordered a0, a1, b1, a2, b2, ..., RMS residual of the fit).
    """
    cols = [np.ones_like(phase)]
    for k in range(1, n_harmonics + 1):
        cols += [np.cos(2 * np.pi * k * phase), np.sin(2 * np.pi * k * phase)]
    basis = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(basis, values, rcond=None)
    return coef, float(np.sqrt(np.mean((basis @ coef - values) ** 2)))


def fourier_series(coef: np.ndarray, phase: float, rate: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, time derivative and second derivative of a :func:`fourier_fit` series at a phase (cycles),
    for a phase rate (cycles/s)."""
    nh = (coef.shape[0] - 1) // 2
    k = np.arange(1, nh + 1)
    ang = 2 * np.pi * k * phase
    a, b = coef[1::2], coef[2::2]
    w = 2 * np.pi * k * rate
    c, s_ = np.cos(ang)[:, None], np.sin(ang)[:, None]
    val = coef[0] + (a * c + b * s_).sum(axis=0)
    d1 = (w[:, None] * (-a * s_ + b * c)).sum(axis=0)
    d2 = (-(w**2)[:, None] * (a * c + b * s_)).sum(axis=0)
    return val, d1, d2


class MeasuredKinematics(Kinematics):
    """Measured periodic kinematics from a table, fitted by a Fourier series in the wingbeat phase.

    The table holds one wingbeat (or several whole ones) sampled at strictly increasing times; the
    period is the table's time span unless given. The fit is a least-squares Fourier series of
    ``n_harmonics`` harmonics per angle, so derivatives are analytic.

    Args:
        t: (N,) sample times, s, strictly increasing.
        angles: (N, 2, 3) [left, right] x [phi, theta, psi], rad, in the joint conventions of this module.
        n_harmonics: harmonics of the fit (2 n_harmonics + 1 <= N).
        period: s; default: the span of t plus one mean sample interval (the table is one period
            sampled without its end point) -- give it explicitly when the table repeats its first row.
    """

    kernel = KERNEL_FOURIER

    def __init__(self, t, angles, n_harmonics: int = 8, period: float | None = None) -> None:
        t = np.asarray(t, dtype=float)
        angles = np.asarray(angles, dtype=float)
        if t.ndim != 1 or t.size < 3:
            raise ValueError(f"t must be a 1-D array of at least 3 samples, got shape {t.shape}")
        if angles.shape != (t.size, 2, 3):
            raise ValueError(f"angles must have shape ({t.size}, 2, 3), got {angles.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("t contains NaN or infinite values")
        bad = np.argwhere(~np.isfinite(angles))
        if bad.size:
            i, w, j = bad[0]
            raise ValueError(f"angles contain NaN/inf (first at row {i}, wing {w}, angle {j})")
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0))
            raise ValueError(f"time column must be strictly increasing: t[{i + 1}] = {t[i + 1]} <= t[{i}] = {t[i]}")
        n_harmonics = int(n_harmonics)
        if n_harmonics < 1 or 2 * n_harmonics + 1 > t.size:
            raise ValueError(f"n_harmonics = {n_harmonics} must be in [1, {(t.size - 1) // 2}] for {t.size} samples")
        if period is None:
            period = (t[-1] - t[0]) + float(np.mean(dt))
        period = _check("period", period, 0.0, 1e3, lo_open=True, unit=" s")
        super().__init__(1.0 / period)
        coef, self.fit_rms = fourier_fit((t - t[0]) / period, angles.reshape(t.size, 6), n_harmonics)
        self.coef = np.ascontiguousarray(coef.T.reshape(2, 3, 2 * n_harmonics + 1))
        self.t0 = float(t[0])

    @classmethod
    def from_csv(cls, path, n_harmonics: int = 8, angle_unit: str = "deg", period: float | None = None):
        """Read a CSV with a header ``t, phi_left, theta_left, psi_left, phi_right, theta_right, psi_right``.

        ``t`` in seconds; angles in ``angle_unit`` ("deg" or "rad").
        """
        if angle_unit not in ("deg", "rad"):
            raise ValueError(f"angle_unit = {angle_unit!r}; allowed: 'deg', 'rad'")
        names = ["t", "phi_left", "theta_left", "psi_left", "phi_right", "theta_right", "psi_right"]
        path = Path(path)
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [n for n in names if n not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: missing column(s) {missing}; expected {names}")
            rows = []
            for lineno, row in enumerate(reader, start=2):
                try:
                    rows.append([float(row[n]) for n in names])
                except (TypeError, ValueError):
                    raise ValueError(f"{path}:{lineno}: non-numeric value in {row}") from None
        data = np.asarray(rows, dtype=float)
        if data.shape[0] < 3:
            raise ValueError(f"{path}: needs at least 3 rows, has {data.shape[0]}")
        ang = data[:, 1:].reshape(-1, 2, 3)
        if angle_unit == "deg":
            ang = np.radians(ang)
        return cls(data[:, 0], ang, n_harmonics=n_harmonics, period=period)

    def evaluate(self, p, q, qd, qdd, phi_latch=None) -> None:
        fourier_eval(self.coef, float(p), self.frequency, q, qd, qdd)

