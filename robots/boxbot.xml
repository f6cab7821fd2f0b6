<!--
  boxbot: a hand-written two-wheeled robot in the style of public TWIR files (not this project's):
  it faces +y, its chassis body is unnamed with its origin at the box's centre, the wheel joints'
  axes are mirrored (each points outwards), the wheels are driven by velocity actuators, the
  materials and the floor come from an included scene file (the floor 2 cm up), the wheel-floor
  friction is set by explicit contact pairs, and every inertia comes from the geometry
  (inertiafromgeom, masses on the geoms). The tyres are cylinders (their mass and inertia); each
  touches the floor through a sphere of the tyre's radius, as models/twir.xml does. (The importer
  would do that itself for cylinder colliders: their two rim contacts scrub when the robot turns and
  MuJoCo's soft contact lifts a scrubbing wheel, docs/mjcf_import.md "Cylinder wheels".) A battery
  and a sensor head are bodies fixed under the chassis. `twir robot robots/boxbot.yaml` shows what the importer reads from it.

  Parts: box shell 0.10 (across) x 0.06 (deep) x 0.18 (tall) m, 0.8 kg, centre 0.12 m above the
  axle; battery 0.08 x 0.05 x 0.03 m, 0.25 kg, 0.03 m above the axle; head a 0.03 m sphere, 0.05 kg,
  0.235 m above the axle; wheels cylinders of radius 0.04 m, 0.024 m wide, 0.06 kg, 0.17 m apart.
-->
<mujoco model="boxbot">
  <compiler angle="degree" inertiafromgeom="auto"/>
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="10"/>
  <include file="boxbot_scene.xml"/>

  <default>
    <default class="deco">
      <geom contype="0" conaffinity="0" group="2" mass="0"/>
    </default>
    <default class="tyre">
      <geom type="cylinder" size="0.04 0.012" contype="0" conaffinity="0" group="2" material="rubber"/>
    </default>
    <default class="contact_ball">
      <geom type="sphere" size="0.04" contype="0" conaffinity="0" condim="3" mass="0" group="3"/>
    </default>
  </default>

  <worldbody>
    <body pos="0 0 0.3">
      <freejoint/>
      <geom type="box" size="0.05 0.03 0.09" pos="0 0 0" mass="0.8" material="shell"/>
      <geom class="deco" type="cylinder" size="0.004 0.03" pos="0 0.035 0.06" euler="90 0 0" rgba="1 1 1 1"/>
      <body name="battery" pos="0 0 -0.09">
        <geom type="box" size="0.04 0.025 0.015" mass="0.25" material="battery"/>
      </body>
      <body name="head" pos="0 0 0.115">
        <geom type="sphere" size="0.03" mass="0.05" material="sensor"/>
      </body>
      <body name="wheel_left" pos="-0.085 0 -0.12">
        <joint name="wheel_left_joint" type="hinge" axis="-1 0 0" damping="0.008"/>
        <geom name="tyre_left_disc" class="tyre" zaxis="1 0 0" mass="0.06"/>
        <geom name="tyre_left" class="contact_ball"/>
        <geom class="deco" type="box" size="0.013 0.03 0.004" material="shell"/>
      </body>
      <body name="wheel_right" pos="0.085 0 -0.12">
        <joint name="wheel_right_joint" type="hinge" axis="1 0 0" damping="0.008"/>
        <geom name="tyre_right_disc" class="tyre" zaxis="1 0 0" mass="0.06"/>
        <geom name="tyre_right" class="contact_ball"/>
        <geom class="deco" type="box" size="0.013 0.03 0.004" material="shell"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair geom1="tyre_left" geom2="ground" friction="1 1 0.005 0.0001 0.0001"/>
    <pair geom1="tyre_right" geom2="ground" friction="1 1 0.005 0.0001 0.0001"/>
  </contact>

  <actuator>
    <velocity name="drive_left" joint="wheel_left_joint" kv="0.3" ctrlrange="-30 30"/>
    <velocity name="drive_right" joint="wheel_right_joint" kv="0.3" ctrlrange="-30 30"/>
  </actuator>

  <sensor>
    <jointvel name="encoder_left" joint="wheel_left_joint"/>
    <jointvel name="encoder_right" joint="wheel_right_joint"/>
  </sensor>
</mujoco>
