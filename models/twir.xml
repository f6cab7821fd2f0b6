<!--
  Two-wheeled inverted robot (TWIR) of the paper, nominal parameters (§4).

  Frames: the chassis frame sits at the middle of the wheel axle, x forward, y to the left, z up.
  The body's centre of mass is l above the axle. Wheels turn about +y; a positive wheel torque
  drives the robot forward (+x) and pitches the body backward (reaction on the chassis).

  Every mass, inertia, length and damping here is overwritten by twir_mj.mjcf.build_model from a
  Params object, so the perturbed robot of case 3 is generated, never hand-edited; the numbers
  below are the nominal ones so that this file also loads on its own (e.g. in `simulate`).

  Wheel collider: a sphere of radius r. It touches the floor in one point under the axle, at
  any pitch, like the paper's rolling disc, and it cannot produce the scrub torque about the
  vertical that a wide cylinder's several rim contacts give when the robot turns (the paper
  model has no such torque). condim 3 with an elliptic cone, impratio 10 and the noslip solver
  keep the tangential creep of the soft contact small (slip is measured in the tests).

  Contact softness (measured by `twir validate --options`; figures in docs/validation.md): the
  wheel colliders have priority 1, so the wheel-floor contact uses exactly the solref/solimp
  written here (without a priority MuJoCo averages them with the floor's defaults). Adopted:
  solref 0.016 1, solimp 0.9125 0.96. It was the best of the side-by-side comparison: in case 3
  the observer's first compensation holds friction at its limit for a few ms but lifts no wheel
  (1.4 mrad from the analytic plant in pitch), and the robot completes 5 of 6 nearby case-3
  starts (theta0 0.25-0.32 rad, mu 15-30). The previous solref 0.012 / solimp 0.925 0.97 lifted a
  wheel (21 mrad apart) and completed 3 of 6. The price: the soft contact's own tangential
  damping adds +0.42 /s (nominal) and +0.31 /s (case 3) to a44, -1 % and -5 % of eq. (13)'s
  value; net of it the linearisation agrees within 0.3 % (tests/test_mujoco_model.py).
  Stiffer contacts (solref 4 or 2 ms) roll closest (0.4-0.5 mrad) but make case 3 fall from
  every start: a stiff contact lets the unloaded wheel bounce. A cylinder collider (its scrub
  torque: 0.26 rad heading error) and a pyramidal cone make case 3 fall too; condim 4/6 add a
  torsional/rolling friction the paper lacks (up to 0.02 rad heading error); impratio 1 and a
  0.25 ms timestep complete 4 of the 6 nearby starts; a 1 ms timestep doubles the rolling error.

  Friction: the paper's model rolls without slip under any force. Its controllers ask for much
  more than rubber gives: along the paper's case 2 and 3 runs on the analytic model the ratio of
  tangential to normal ground force reaches about 8 in the first 10 ms (the observer's first
  compensation), and per wheel more. With mu = 1, 3, 5 or 10 the MuJoCo robot slips at start,
  the encoder odometry then reads wheel spin, and the observer-based loop runs away; mu = 20
  reproduces the paper. The default is therefore mu = 20 (wheel and floor); a scenario's
  plant.friction sets a realistic value to see where the paper's controllers break.
-->
<mujoco model="twir">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.0005" integrator="implicitfast" cone="elliptic" impratio="10"
          noslip_iterations="4"/>

  <default>
    <default class="twir">
      <joint damping="0"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3" density="0"/>
      </default>
      <default class="wheel">
        <joint type="hinge" axis="0 1 0" damping="0.005"/>
        <default class="wheel_collision">
          <geom type="sphere" size="0.033" group="3" condim="3" friction="20 0.005 0.0001"
                priority="1" solref="0.016 1" solimp="0.9125 0.96 0.001" density="0"/>
        </default>
        <default class="wheel_visual">
          <geom type="cylinder" size="0.033 0.008" zaxis="0 1 0" contype="0" conaffinity="0"
                group="2" density="0" material="tyre"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="body" rgba="0.20 0.45 0.80 1"/>
    <material name="tyre" rgba="0.10 0.10 0.10 1"/>
    <material name="hub" rgba="0.85 0.65 0.15 1"/>
  </asset>

  <worldbody>
    <body name="chassis" pos="0 0 0.033" childclass="twir">
      <freejoint name="root"/>
      <inertial pos="0 0 0.1" mass="0.765" diaginertia="0.014544515625 0.003825 0.014544515625"/>
      <geom name="chassis_visual" class="visual" type="box" size="0.03 0.06 0.1" pos="0 0 0.1"
            material="body"/>
      <geom name="chassis_collision" class="collision" type="box" size="0.03 0.06 0.1"
            pos="0 0 0.1"/>
      <site name="imu" pos="0 0 0" size="0.005"/>
      <site name="com" pos="0 0 0.1" size="0.005"/>
      <camera name="track" mode="trackcom" pos="0.9 -1.6 0.7" xyaxes="0.87 0.49 0 -0.2 0.36 0.91"/>
      <camera name="side" mode="trackcom" pos="0 -1.2 0.25" xyaxes="1 0 0 0 0.2 1"/>
      <body name="left_wheel" pos="0 0.0975 0">
        <joint name="left_wheel" class="wheel"/>
        <inertial pos="0 0 0" mass="0.03" diaginertia="8.1675e-06 1.6335e-05 8.1675e-06"/>
        <geom name="left_wheel_collision" class="wheel_collision"/>
        <geom name="left_wheel_visual" class="wheel_visual"/>
        <geom name="left_wheel_hub" class="visual" type="box" size="0.024 0.0085 0.004"
              material="hub"/>
      </body>
      <body name="right_wheel" pos="0 -0.0975 0">
        <joint name="right_wheel" class="wheel"/>
        <inertial pos="0 0 0" mass="0.03" diaginertia="8.1675e-06 1.6335e-05 8.1675e-06"/>
        <geom name="right_wheel_collision" class="wheel_collision"/>
        <geom name="right_wheel_visual" class="wheel_visual"/>
        <geom name="right_wheel_hub" class="visual" type="box" size="0.024 0.0085 0.004"
              material="hub"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="left_wheel" joint="left_wheel" gear="1"/>
    <motor name="right_wheel" joint="right_wheel" gear="1"/>
  </actuator>

  <sensor>
    <framequat name="chassis_quat" objtype="site" objname="imu"/>
    <gyro name="chassis_gyro" site="imu"/>
    <framepos name="axle_pos" objtype="site" objname="imu"/>
    <framelinvel name="axle_linvel" objtype="site" objname="imu"/>
    <jointpos name="left_wheel_angle" joint="left_wheel"/>
    <jointpos name="right_wheel_angle" joint="right_wheel"/>
    <jointvel name="left_wheel_speed" joint="left_wheel"/>
    <jointvel name="right_wheel_speed" joint="right_wheel"/>
    <!-- Traction: each wheel collider's contact force in the contact frame (normal, tangent 1,
         tangent 2) [N], the values mj_contactForce gives; a sphere on the floor has one contact.
         An acceleration-stage sensor (after the constraint solver and noslip): it reads the
         forces and changes nothing of the simulation. -->
    <contact name="left_wheel_contact" geom1="left_wheel_collision" data="force" num="1"/>
    <contact name="right_wheel_contact" geom1="right_wheel_collision" data="force" num="1"/>
    <!-- Slip: the sliding speed of each wheel's material point at its contact, v_c = v_g + ω ×
         (p_c − p_g), in the contact's tangent plane (sensing.sliding_speed): the same contact's
         position and normal (world frame), and the wheel collider's position, linear and angular
         velocity (world frame). Position and velocity-stage sensors: they change nothing. -->
    <contact name="left_wheel_contact_point" geom1="left_wheel_collision" data="pos normal" num="1"/>
    <contact name="right_wheel_contact_point" geom1="right_wheel_collision" data="pos normal" num="1"/>
    <framepos name="left_wheel_centre" objtype="geom" objname="left_wheel_collision"/>
    <framepos name="right_wheel_centre" objtype="geom" objname="right_wheel_collision"/>
    <framelinvel name="left_wheel_linvel" objtype="geom" objname="left_wheel_collision"/>
    <framelinvel name="right_wheel_linvel" objtype="geom" objname="right_wheel_collision"/>
    <frameangvel name="left_wheel_angvel" objtype="geom" objname="left_wheel_collision"/>
    <frameangvel name="right_wheel_angvel" objtype="geom" objname="right_wheel_collision"/>
  </sensor>

  <keyframe>
    <key name="upright" qpos="0 0 0.033 1 0 0 0 0 0"/>
  </keyframe>
</mujoco>
