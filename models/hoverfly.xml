<!--
  hoverfly: an Eristalis-like hovering fly for the inertia-versus-aerodynamics experiment of the seed's
  section 5.2.4 (SI units).

  Wing length 11 mm (Eristalis: 9.75-13 mm), beta planform r2_hat = 0.55, R^2/S = 3.3, pitch axis (elastic
  axis) at 25 % chord, 0.25 mg per wing, body 100 mg, 186 Hz wingbeat (hoverflies: 186 +- 43 Hz), stroke
  amplitude 100 deg, mid-stroke angle of attack 42 deg (Le Roy et al. 2024, reference/structure.md 4.1).
  Eristalis wing mass, EI and GJ are not available (reference/structure.md 4.1, 4.3): EI and GJ are
  chosen so that the first bending mode is 2.6 times the wingbeat (the honeybee's ratio, the low end of
  insect data) and the first torsion mode about 2 times, with the exponential base-to-tip decline of
  Combes & Daniel (2003b) and the blowfly's root-to-tip ratio (Lehmann et al. 2011). About 215 physics
  steps per wingbeat. Frames and joints as in fmav.xml.
-->
<mujoco model="hoverfly">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="2.5e-05" integrator="implicitfast" density="0" viscosity="0"/>

  <custom>
    <numeric name="hoverfly/fluid_density" data="1.225"/>
    <numeric name="hoverfly/wing_length" data="0.011"/>
    <numeric name="hoverfly/wing_aspect_ratio" data="3.3"/>
    <numeric name="hoverfly/wing_r2_hat" data="0.55"/>
    <numeric name="hoverfly/wing_pitch_axis" data="0.25"/>
    <numeric name="hoverfly/wing_mass" data="2.5e-07"/>
    <numeric name="hoverfly/n_strips" data="16"/>
    <numeric name="hoverfly/frequency" data="186"/>
    <numeric name="hoverfly/stroke_amplitude_deg" data="100"/>
    <numeric name="hoverfly/pitch_amplitude_deg" data="48"/>
    <numeric name="hoverfly/pitch_sharpness" data="3"/>
    <numeric name="hoverfly/wing_EI_root" data="4.3e-07"/>
    <numeric name="hoverfly/wing_EI_decay" data="3.2"/>
    <numeric name="hoverfly/wing_GJ_root" data="2.9e-08"/>
    <numeric name="hoverfly/wing_GJ_decay" data="3"/>
    <numeric name="hoverfly/wing_lumps" data="20"/>
    <numeric name="hoverfly/wing_damping" data="0.03"/>
    <text name="hoverfly/planform" data="beta"/>
  </custom>

  <default>
    <default class="hoverfly">
      <joint damping="0" armature="0" limited="true"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="wing_visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.8 0.85 0.9 0.4"/>
      </default>
      <default class="stroke">
        <joint range="-2.2 2.2"/>
        <position kp="1.25e-3" kv="1.5e-7" ctrlrange="-3.14 3.14"/>
      </default>
      <default class="deviation">
        <joint range="-0.9 0.9"/>
        <position kp="1.25e-3" kv="1.5e-7" ctrlrange="-3.14 3.14"/>
      </default>
      <default class="pitch">
        <joint range="-2.5 2.5"/>
        <position kp="2.65e-4" kv="1.6e-8" ctrlrange="-3.14 3.14"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 1" dir="0 0 -1" directional="true"/>
    <body name="hoverfly" pos="0 0 0.1" childclass="hoverfly">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="1e-04" diaginertia="9e-10 9e-10 9e-10"/>
      <geom name="body_visual" class="visual" type="ellipsoid" size="0.0065 0.003 0.003" rgba="0.4 0.3 0.1 1"/>
      <site name="imu" pos="0 0 0" size="0.0005"/>
      <body name="wing_left" pos="0 0.0015 0.001" quat="0.5 0.5 0.5 0.5">
        <inertial pos="0.0053751593 -0.00089395595 0" mass="2.5e-07"
                  fullinertia="2.8410777e-13 1.9275454e-12 2.2116365e-12 -1.4521232e-14 0 0"/>
        <joint name="stroke_left" class="stroke" axis="0 -1 0"/>
        <joint name="deviation_left" class="deviation" axis="0 0 1"/>
        <joint name="pitch_left" class="pitch" axis="1 0 0"/>
        <geom name="wing_left_visual" class="wing_visual" pos="0.0055 -0.0008 0" size="0.0055 0.0017 0.00002"/>
      </body>
      <body name="wing_right" pos="0 -0.0015 0.001" quat="-0.5 -0.5 0.5 0.5">
        <inertial pos="0.0053751593 -0.00089395595 0" mass="2.5e-07"
                  fullinertia="2.8410777e-13 1.9275454e-12 2.2116365e-12 -1.4521232e-14 0 0"/>
        <joint name="stroke_right" class="stroke" axis="0 1 0"/>
        <joint name="deviation_right" class="deviation" axis="0 0 1"/>
        <joint name="pitch_right" class="pitch" axis="-1 0 0"/>
        <geom name="wing_right_visual" class="wing_visual" pos="0.0055 -0.0008 0" size="0.0055 0.0017 0.00002"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="stroke_left" class="stroke" joint="stroke_left"/>
    <position name="deviation_left" class="deviation" joint="deviation_left"/>
    <position name="pitch_left" class="pitch" joint="pitch_left"/>
    <position name="stroke_right" class="stroke" joint="stroke_right"/>
    <position name="deviation_right" class="deviation" joint="deviation_right"/>
    <position name="pitch_right" class="pitch" joint="pitch_right"/>
  </actuator>

  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <velocimeter name="velocimeter" site="imu"/>
    <framequat name="framequat" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
