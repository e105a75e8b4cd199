<!--
  neurodob car: a B-segment front-wheel-drive hatchback matching the NeuroDOB paper's Table II.
  The car only; scene.xml includes it. Derivation of every number: README.md beside this file.
  The numbers here are the `default` plant profile; neurodob.plant rebuilds masses, geometry,
  springs and servo gains from the PlantConfig with mujoco.MjSpec, so a profile overrides them.

  Tyres: sphere wheels with frictionless contacts (condim 1). MuJoCo supplies only the normal load
  (touch sensors); the tyre model in neurodob/tyre.py computes the tyre forces from slip (wheel-frame
  velocimeters) and load and applies them between mj_step1 and mj_step2.
-->
<mujoco model="neurodob_car">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="car">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.75 0.1 0.1 1"/>
      </default>
      <default class="wheel">
        <!-- collides with the ground only (ground has conaffinity 1, wheels conaffinity 0) -->
        <geom type="sphere" size="0.31" contype="1" conaffinity="0" condim="1" group="3"
              solref="0.01 1" solimp="0.95 0.99 0.001" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="tyre_visual">
        <geom type="cylinder" size="0.31 0.1" euler="1.5707963 0 0" contype="0" conaffinity="0"
              group="2" density="0" rgba="0.12 0.12 0.12 1"/>
      </default>
      <default class="suspension">
        <!-- stiffness and damping per corner below (ride frequency 1.5 Hz, damping ratio 0.4 of each
             corner's sprung mass); springref = -g / (2 pi f)^2 puts the chassis at its design height -->
        <joint type="slide" axis="0 0 1" range="-0.12 0.12" springref="-0.11044" armature="1"/>
      </default>
      <default class="steer">
        <joint type="hinge" axis="0 0 1" range="-0.65 0.65" damping="0" armature="0.5"/>
      </default>
      <default class="wheel_site">
        <site type="sphere" size="0.34" pos="0 0 -0.31" group="4" rgba="0 1 0 0.1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- chassis frame origin = whole-car centre of gravity at static ride height (x forward, y left) -->
    <body name="chassis" pos="0 0 0.52" childclass="car">
      <freejoint name="root"/>
      <inertial pos="0.0182915 0 0.0140704" mass="1194" diaginertia="456.9 1599.15 1335.64"/>
      <geom name="body_lower" class="visual" type="box" size="2.0 0.85 0.3" pos="-0.25 0 0.05"/>
      <geom name="body_cabin" class="visual" type="box" size="1.1 0.75 0.28" pos="-0.45 0 0.6"
            rgba="0.6 0.7 0.85 0.8"/>
      <site name="cg" pos="0 0 0" size="0.05" group="4"/>
      <!-- chase camera rides with the chassis: 9 m behind, 3.5 m above, looking ahead and down -->
      <camera name="chase" pos="-9 0 3.0" xyaxes="0 -1 0 0.25 0 1" fovy="50"/>

      <body name="front_left_hub" pos="1.016 0.75 -0.21">
        <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
        <joint name="front_left_suspension" class="suspension" stiffness="32506.5" damping="2759.24"/>
        <body name="front_left_knuckle">
          <joint name="front_left_steer" class="steer"/>
          <geom name="front_left_wheel" class="wheel" mass="19"/>
          <geom name="front_left_tyre" class="tyre_visual"/>
          <site name="front_left_wheel_site" class="wheel_site"/>
        </body>
      </body>
      <body name="front_right_hub" pos="1.016 -0.75 -0.21">
        <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
        <joint name="front_right_suspension" class="suspension" stiffness="32506.5" damping="2759.24"/>
        <body name="front_right_knuckle">
          <joint name="front_right_steer" class="steer"/>
          <geom name="front_right_wheel" class="wheel" mass="19"/>
          <geom name="front_right_tyre" class="tyre_visual"/>
          <site name="front_right_wheel_site" class="wheel_site"/>
        </body>
      </body>
      <body name="rear_left_hub" pos="-1.562 0.75 -0.21">
        <joint name="rear_left_suspension" class="suspension" stiffness="20522.8" damping="1742.03"/>
        <geom name="rear_left_wheel" class="wheel" mass="20"/>
        <geom name="rear_left_tyre" class="tyre_visual"/>
        <site name="rear_left_wheel_site" class="wheel_site"/>
      </body>
      <body name="rear_right_hub" pos="-1.562 -0.75 -0.21">
        <joint name="rear_right_suspension" class="suspension" stiffness="20522.8" damping="1742.03"/>
        <geom name="rear_right_wheel" class="wheel" mass="20"/>
        <geom name="rear_right_tyre" class="tyre_visual"/>
        <site name="rear_right_wheel_site" class="wheel_site"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="front_left_steer" joint="front_left_steer" kp="50000" dampratio="1"
              ctrlrange="-0.6 0.6"/>
    <position name="front_right_steer" joint="front_right_steer" kp="50000" dampratio="1"
              ctrlrange="-0.6 0.6"/>
  </actuator>

  <sensor>
    <!-- wheel-frame velocity (x along the wheel heading, y lateral): slip angles -->
    <velocimeter name="front_left_velocity" site="front_left_wheel_site"/>
    <velocimeter name="front_right_velocity" site="front_right_wheel_site"/>
    <velocimeter name="rear_left_velocity" site="rear_left_wheel_site"/>
    <velocimeter name="rear_right_velocity" site="rear_right_wheel_site"/>
    <!-- normal load of each tyre -->
    <touch name="front_left_load" site="front_left_wheel_site"/>
    <touch name="front_right_load" site="front_right_wheel_site"/>
    <touch name="rear_left_load" site="rear_left_wheel_site"/>
    <touch name="rear_right_load" site="rear_right_wheel_site"/>
  </sensor>
</mujoco>
