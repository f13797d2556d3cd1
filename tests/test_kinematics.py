"""Wing kinematics: analytic derivatives, rotation timing, split cycle, deviation shapes, tables, bad input."""

import math

import numpy as np
import pytest

from fmav_mujoco import kinematics as K


def _numeric_derivatives(kin, t, h=1e-6):
    q0, _, _ = kin.angles(t - h)
    q1, qd, qdd = kin.angles(t)
    q2, _, _ = kin.angles(t + h)
    return (q2 - q0) / (2 * h), (q2 - 2 * q1 + q0) / h**2, qd, qdd


@pytest.mark.parametrize("kw", [
    dict(),
    dict(stroke_shape=0.9, pitch_sharpness=5.0, pitch_advance=0.08, deviation_amplitude_deg=10,
         deviation_mode="figure_eight", stroke_offset_deg=10, pitch_offset_deg=5),
    dict(split_cycle=0.4, deviation_amplitude_deg=8, deviation_mode="u_shape", deviation_offset_deg=3),
    dict(deviation_amplitude_deg=8, deviation_mode="oval", pitch_advance=-0.05, stroke_plane_deg=20),
])
def test_harmonic_derivatives_are_analytic(kw):
    kin = K.Harmonic(frequency=25.0, **kw)
    # avoid the split-cycle reversals, where the warped phase has a kink in its rate
    for t in np.linspace(0.001, 0.039, 37):
        frac = (t * 25.0) % 1.0
        if min(abs(frac - kin.left.split_cycle), frac, 1 - frac) < 1e-3:
            continue
        num_d, num_dd, qd, qdd = _numeric_derivatives(kin, t)
        np.testing.assert_allclose(qd, num_d, rtol=1e-5, atol=1e-4 * np.abs(qd).max())
        np.testing.assert_allclose(qdd, num_dd, rtol=1e-3, atol=2e-3 * np.abs(qdd).max())


def test_stroke_runs_rear_to_front_on_the_downstroke():
    kin = K.Harmonic(frequency=10.0, stroke_amplitude_deg=120, stroke_offset_deg=10)
    q, qd, _ = kin.angles(np.array([0.0, 0.025, 0.05]))
    np.testing.assert_allclose(np.degrees(q[:, 0, 0]), [10 - 60, 10, 10 + 60], atol=1e-9)
    assert qd[1, 0, 0] > 0  # forward at mid-downstroke
    # mid-downstroke: leading edge tilted forward by the pitch amplitude (angle of attack 45 deg)
    assert math.degrees(q[1, 0, 2]) == pytest.approx(45.0)


def _flip_time(kin, t):
    """Time (cycles) at which the pitch crosses the vertical near the stroke reversal at phase 0.5."""
    q, _, _ = kin.angles(t)
    psi = q[:, 0, 2]
    i = np.flatnonzero(np.diff(np.sign(psi)) != 0)[0]
    return t[i] * kin.frequency


@pytest.mark.parametrize("advance, expected", [(0.08, "advanced"), (0.0, "symmetric"), (-0.08, "delayed")])
def test_rotation_timing(advance, expected):
    kin = K.Harmonic(frequency=1.0, pitch_advance=advance)
    t = np.linspace(0.2, 0.8, 60001)
    flip = _flip_time(kin, t)
    assert flip == pytest.approx(0.5 - advance, abs=1e-4)
    assert {"advanced": flip < 0.5 - 1e-3, "symmetric": abs(flip - 0.5) < 1e-3,
            "delayed": flip > 0.5 + 1e-3}[expected]


def test_rotation_duration_matches_sharpness():
    for duration in (0.05, 0.1, 0.2, 0.3):
        c = K.pitch_sharpness_for_rotation_duration(duration)
        kin = K.Harmonic(frequency=1.0, pitch_sharpness=c)
        t = np.linspace(0.0, 1.0, 200001)
        q, _, _ = kin.angles(t)
        in_flip = np.abs(q[:, 0, 2]) < 0.9 * kin.left.pitch_amplitude
        assert in_flip.mean() / 2 == pytest.approx(duration, abs=2e-4)


def test_split_cycle_moves_the_reversal():
    kin = K.Harmonic(frequency=1.0, split_cycle=0.35)
    t = np.linspace(0, 1, 100001)
    q, qd, _ = kin.angles(t)
    front = t[np.argmax(q[:, 0, 0])]
    assert front == pytest.approx(0.35, abs=1e-4)
    # the period is unchanged and the stroke covers the same amplitude
    assert np.degrees(q[:, 0, 0].max() - q[:, 0, 0].min()) == pytest.approx(140.0, abs=1e-6)


def test_deviation_shapes():
    t = np.linspace(0, 1, 4001)
    fig8 = K.Harmonic(frequency=1.0, deviation_amplitude_deg=10, deviation_mode="figure_eight").angles(t)[0]
    ushape = K.Harmonic(frequency=1.0, deviation_amplitude_deg=10, deviation_mode="u_shape").angles(t)[0]
    oval = K.Harmonic(frequency=1.0, deviation_amplitude_deg=10, deviation_mode="oval").angles(t)[0]
    phi = fig8[:, 0, 0]
    # figure of eight: at the same stroke angle (front quarter), down- and upstroke deviate oppositely
    i_down = np.argmin(np.abs(t - 0.375))
    i_up = np.argmin(np.abs(t - 0.625))
    assert phi[i_down] == pytest.approx(phi[i_up], abs=1e-9)
    assert fig8[i_down, 0, 1] == pytest.approx(-fig8[i_up, 0, 1], abs=1e-9)
    assert abs(fig8[i_down, 0, 1]) > math.radians(9)
    # U shape: tip up at both reversals, down at mid-stroke of both half-strokes
    assert ushape[0, 0, 1] == pytest.approx(math.radians(10))
    assert ushape[1000, 0, 1] == pytest.approx(math.radians(-10))
    assert ushape[3000, 0, 1] == pytest.approx(math.radians(-10))
    # oval: up on the downstroke, down on the upstroke
    assert oval[1000, 0, 1] > 0 > oval[3000, 0, 1]


def test_left_right_differences():
    kin = K.Harmonic(frequency=20.0, left=dict(stroke_amplitude_deg=150), right=dict(stroke_amplitude_deg=110))
    q, _, _ = kin.angles(np.linspace(0, 0.05, 2001))
    assert np.degrees(np.ptp(q[:, 0, 0])) == pytest.approx(150.0, abs=1e-6)
    assert np.degrees(np.ptp(q[:, 1, 0])) == pytest.approx(110.0, abs=1e-6)


@pytest.mark.parametrize("kw, name", [
    (dict(frequency=0.0), "frequency"),
    (dict(frequency=-3.0), "frequency"),
    (dict(frequency=float("nan")), "frequency"),
    (dict(stroke_amplitude_deg=200), "stroke_amplitude"),
    (dict(stroke_amplitude_deg=float("nan")), "stroke_amplitude_deg"),
    (dict(split_cycle=0.95), "split_cycle"),
    (dict(pitch_amplitude_deg=100), "pitch_amplitude"),
    (dict(pitch_advance=0.7), "pitch_advance"),
    (dict(stroke_shape=1.0), "stroke_shape"),
    (dict(deviation_mode="zigzag"), "deviation_mode"),
    (dict(stroke_offset_deg=50, stroke_amplitude_deg=180), "stroke_offset"),
    (dict(right=dict(pitch_sharpness=-1)), "pitch_sharpness"),
    (dict(stroke_amplitud_deg=100), "unknown kinematic parameter"),
])
def test_bad_kinematics_raise_value_error_naming_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        K.Harmonic(**kw)


def test_measured_kinematics_fits_and_reproduces_a_table(tmp_path):
    truth = K.Harmonic(frequency=20.0, pitch_sharpness=1.0, deviation_amplitude_deg=5, deviation_mode="figure_eight")
    t = np.arange(0, 0.05, 0.05 / 200)
    q, qd, _ = truth.angles(t)
    path = tmp_path / "kin.csv"
    header = "t,phi_left,theta_left,psi_left,phi_right,theta_right,psi_right"
    np.savetxt(path, np.column_stack([t, np.degrees(q.reshape(len(t), 6))]), delimiter=",", header=header, comments="")
    meas = K.MeasuredKinematics.from_csv(path, n_harmonics=15)
    assert meas.frequency == pytest.approx(20.0)
    qm, qdm, _ = meas.angles(t)
    assert np.abs(qm - q).max() < math.radians(0.05)
    assert np.abs(qdm - qd).max() < 0.01 * np.abs(qd).max()


def test_measured_kinematics_rejects_bad_tables(tmp_path):
    t = np.linspace(0, 1, 20)
    ang = np.zeros((20, 2, 3))
    bad_t = t.copy()
    bad_t[5] = bad_t[4]
    with pytest.raises(ValueError, match="strictly increasing"):
        K.MeasuredKinematics(bad_t, ang)
    ang_nan = ang.copy()
    ang_nan[3, 1, 2] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        K.MeasuredKinematics(t, ang_nan)
    with pytest.raises(ValueError, match="n_harmonics"):
        K.MeasuredKinematics(t, ang, n_harmonics=10)
    path = tmp_path / "bad.csv"
    path.write_text("t,phi_left\n0,1\n")
    with pytest.raises(ValueError, match="missing column"):
        K.MeasuredKinematics.from_csv(path)
