<!--
  robofly: a dynamically scaled Drosophila wing on a fixed base in mineral oil, after Dickinson, Lehmann &
  Sane (1999), for validation (SI units).

  One wing (named wing_left, so that it shares the joint conventions of the fmav model) of length
  R = 0.25 m from the pivot, an Ellington beta planform with r2_hat = 0.584 and R^2/S = 3.64 (the moments of
  the Dickinson 1999 Fig. 1A wing, reference/insect_data.md 4.3, without its root gap), pitch axis at 25 %
  chord, in oil of density 880 kg/m^3 (kinematic viscosity about 1.2e-4 m^2/s), flapping at 0.168 Hz. The
  acrylic wing (2.3 mm thick, 1190 kg/m^3) weighs 47 g; gravity is off because the real wing is supported
  by its gearbox and nearly buoyant. About 1000 physics steps per wingbeat.
-->
<mujoco model="robofly">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.006" integrator="implicitfast" gravity="0 0 0" density="0" viscosity="0"/>

  <custom>
    <numeric name="robofly/fluid_density" data="880"/>
    <numeric name="robofly/wing_length" data="0.25"/>
    <numeric name="robofly/wing_aspect_ratio" data="3.64"/>
    <numeric name="robofly/wing_r2_hat" data="0.584"/>
    <numeric name="robofly/wing_pitch_axis" data="0.25"/>
    <numeric name="robofly/wing_mass" data="0.047"/>
    <numeric name="robofly/n_strips" data="16"/>
    <numeric name="robofly/frequency" data="0.168"/>
    <numeric name="robofly/stroke_amplitude_deg" data="160"/>
    <numeric name="robofly/pitch_amplitude_deg" data="50"/>
    <numeric name="robofly/pitch_sharpness" data="3"/>
    <text name="robofly/planform" data="beta"/>
  </custom>

  <default>
    <default class="robofly">
      <joint damping="0" armature="0" limited="true"/>
      <default class="wing_visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.8 0.8 0.6 0.5"/>
      </default>
      <default class="stroke">
        <joint range="-2.2 2.2"/>
        <position kp="3.6" kv="0.084" ctrlrange="-3.14 3.14"/>
      </default>
      <default class="deviation">
        <joint range="-0.9 0.9"/>
        <position kp="3.6" kv="0.084" ctrlrange="-3.14 3.14"/>
      </default>
      <default class="pitch">
        <joint range="-2.5 2.5"/>
        <position kp="0.41" kv="0.0057" ctrlrange="-3.14 3.14"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light pos="0 0 2" dir="0 0 -1" directional="true"/>
    <body name="robofly" pos="0 0 0.5" childclass="robofly">
      <geom name="gearbox" type="cylinder" size="0.03 0.05" contype="0" conaffinity="0" group="2" density="0"
            rgba="0.3 0.3 0.3 1"/>
      <body name="wing_left" pos="0 0.04 0" quat="0.5 0.5 0.5 0.5">
        <inertial pos="0.13259469 -0.018997287 0" mass="0.047"
                  fullinertia="2.4563411e-05 0.00017554834 0.00020007031 3.1273004e-06 0 0"/>
        <joint name="stroke_left" class="stroke" axis="0 -1 0"/>
        <joint name="deviation_left" class="deviation" axis="0 0 1"/>
        <joint name="pitch_left" class="pitch" axis="1 0 0"/>
        <geom name="wing_left_visual" class="wing_visual" pos="0.125 -0.026 0" size="0.125 0.034 0.00115"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="stroke_left" class="stroke" joint="stroke_left"/>
    <position name="deviation_left" class="deviation" joint="deviation_left"/>
    <position name="pitch_left" class="pitch" joint="pitch_left"/>
  </actuator>
</mujoco>
