"""Menagerie-style model tests: every shipped MJCF compiles, steps with random commands, warns never."""

from importlib import resources

import mujoco
import numpy as np
import pytest

from fmav_mujoco import vehicles

MODELS = sorted(p.name for p in resources.files("fmav_mujoco.models").iterdir() if p.name.endswith(".xml"))


@pytest.mark.parametrize("name", MODELS)
def test_model_compiles_and_steps_with_random_commands(name):
    model = mujoco.MjModel.from_xml_path(str(resources.files("fmav_mujoco.models").joinpath(name)))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    hold = max(1, int(0.05 / model.opt.timestep))
    n = int(1.0 / model.opt.timestep)
    target = rng.uniform(lo, hi)
    for i in range(n):
        if i % hold == 0:
            target = rng.uniform(0.3 * lo, 0.3 * hi)
        data.ctrl[:] = target
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [mujoco.mjtWarning(i).name for i, w in
                                                       enumerate(data.warning) if w.number]
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("preset", sorted(vehicles.PRESETS))
def test_presets_load_and_agree_with_their_planforms(preset):
    v = vehicles.load(preset)
    assert v.planform.length > 0 and v.wing_mass > 0
    if preset == "fmav":
        span = 2 * (abs(v.model.body("wing_left").pos[1]) + v.planform.length)
        assert span <= 0.15
        assert 0.002 <= v.total_mass <= 0.01
        assert 20.0 <= v.default_kinematics.frequency <= 30.0
        assert mujoco.mj_name2id(v.model, mujoco.mjtObj.mjOBJ_KEY, "hover") >= 0
        assert mujoco.mj_name2id(v.model, mujoco.mjtObj.mjOBJ_SITE, "imu") >= 0


def test_malformed_mjcf_gives_one_clear_error(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='a'><geom type='sphere' size='0.1'/></worldbody></mujoco>")
    with pytest.raises(vehicles.VehicleError, match="could not compile broken.xml"):
        vehicles.load(bad)


def test_missing_vehicle_parameters_are_named(tmp_path):
    plain = tmp_path / "plain.xml"
    plain.write_text("<mujoco><worldbody><body name='a'><freejoint/><geom type='sphere' size='0.1'/></body>"
                     "</worldbody></mujoco>")
    with pytest.raises(vehicles.VehicleError, match="planform"):
        vehicles.load(plain)


def test_wing_inertia_contradicting_the_planform_is_refused(tmp_path):
    src = resources.files("fmav_mujoco.models")
    text = src.joinpath("fmav.xml").read_text()
    changed = text.replace('fullinertia="3.2730922e-09 1.8351694e-08', 'fullinertia="6.5e-09 1.8351694e-08', 1)
    assert changed != text
    (tmp_path / "fmav.xml").write_text(changed)
    (tmp_path / "scene.xml").write_text(src.joinpath("scene.xml").read_text())
    with pytest.raises(vehicles.VehicleError, match="wing_left's inertial contradicts its planform"):
        vehicles.load(tmp_path / "scene.xml")


def test_unknown_preset_lists_the_presets():
    with pytest.raises(vehicles.VehicleError, match="presets"):
        vehicles.load("dragonfly")


def test_steps_per_wingbeat_sets_a_copy_of_the_model_time_step():
    v = vehicles.load("fmav")
    dt0 = v.model.opt.timestep
    f = v.default_kinematics.frequency
    w = v.with_steps_per_wingbeat(400)
    assert w.model.opt.timestep == pytest.approx(1.0 / (400 * f), rel=1e-15)
    assert v.model.opt.timestep == dt0 and w.model is not v.model
    assert v.with_steps_per_wingbeat(50, frequency=2 * f).model.opt.timestep == pytest.approx(1.0 / (100 * f))
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match="steps"):
            v.with_steps_per_wingbeat(bad)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="frequency"):
            v.with_steps_per_wingbeat(100, frequency=bad)
