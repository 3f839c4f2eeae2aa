<!--
  Underactuated 3-link brachiation robot of "MPC Applied to Motion Control of an Underactuated
  Brachiation Robot", section II: arm 1, arm 2 and a body that meet at the shoulder, moving in
  the vertical x-z plane under a horizontal line (the paper's y axis is MuJoCo's z).

  Units: metres, kilograms, seconds, newton metres, radians.

  Joint convention (angles counter-clockwise in the x-z plane seen from -y, zero along +x):
    theta1  absolute angle of arm 1 at hand 1 (direction hand 1 -> shoulder), passive;
    theta2  arm 2 relative to arm 1 (the only motor, |torque| <= 30 N m);
    theta3  body relative to arm 1, passive.
  theta = (-3pi/4, -pi/2, pi/4) and theta = (-pi, 0, pi/2) put both hands on the line with
  the body hanging straight down (equal arm lengths).

  Arm 1 is the root of the tree and floats in the plane (slides root_x, root_z); a hand is held
  to the line by the connect constraint grasp_1 or grasp_2, a pivot switched at run time with
  data.eq_active, its line-side anchor (eq_data[3:6]) set to where the hand is at the grasp.
  So either hand can be the fixed one.

  The paper gives no lengths, masses or friction. Chosen here (README, "Parameters the papers
  leave out"): arms 0.5 m, 1.2 kg, uniform rods; body 0.5 m, 3.0 kg, centre of mass 0.25 m from
  the shoulder, uniform rod; viscous friction Fv = 0.05 N m s/rad at the grasping hand's pivot,
  the shoulder motor joint and the body joint.

  Joint stop |theta2| <= 4pi/3 on the shoulder motor joint (arm 2 on arm 1), the one relative
  angle that stays bounded while the robot brachiates. Over a brachiation cycle each arm turns a
  full circle relative to the line and to the hanging body, so theta1 (arm 1 in the plane) and
  theta3 (body on arm 1) have no stops: the paper's bounds on theta1 and theta3 are bounds on
  wrapped coordinates of the fixed hand's chain, which the controller keeps (README).

  Friction at the pivot and body joint belongs to the fixed hand's chain. As loaded, hand 1
  grasps, and the friction is the damping of joints theta1 (pivot), theta2 (shoulder) and
  theta3 (body): this file simulates the documented Fv on its own. When hand 2 grasps, the
  robot adapter moves the pivot and body values onto the fixed tendons pivot_2 (theta1 +
  theta2, arm 2's absolute angle) and body_2 (theta3 - theta2, body relative to arm 2) and
  zeroes them on theta1 and theta3; the tendons carry no damping here.
-->
<mujoco model="brachiation">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="RK4" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="90" elevation="0"/>
    <map znear="0.01"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.85 0.9 0.95" rgb2="0.55 0.6 0.7"
             width="256" height="256"/>
    <material name="line" rgba="0.75 0.55 0.3 1"/>  <!-- reads on dark and light backgrounds -->
    <material name="arm1" rgba="0.15 0.45 0.75 1"/>
    <material name="arm2" rgba="0.85 0.45 0.1 1"/>
    <material name="body" rgba="0.35 0.65 0.35 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
    <joint type="hinge" axis="0 -1 0" range="-4.18879020479 4.18879020479" damping="0.05"
           solreflimit="0.002 1" solimplimit="0.9999 0.9999 0.001 0.5 2"
           armature="0"/>
    <equality solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </default>

  <worldbody>
    <light pos="1 -4 4" dir="0 1 -0.6" diffuse="0.9 0.9 0.9"/>
    <!-- The horizontal line, along x at height 2 m. -->
    <body name="line" pos="0 0 2">
      <geom name="line" type="cylinder" fromto="-3 0 0 8 0 0" size="0.01" material="line"/>
    </body>

    <camera name="side" pos="0.6 -4.2 1.6" xyaxes="1 0 0 0 0 1" fovy="45"/>

    <!-- Arm 1: body frame origin at hand 1, shoulder at x = 0.5. -->
    <body name="arm_1" pos="0 0 2">
      <joint name="root_x" type="slide" axis="1 0 0" limited="false" damping="0"/>
      <joint name="root_z" type="slide" axis="0 0 1" limited="false" damping="0"/>
      <joint name="theta1" limited="false"/>
      <inertial pos="0.25 0 0" mass="1.2" diaginertia="0.0005 0.025 0.025"/>
      <geom name="arm_1" type="capsule" fromto="0 0 0 0.5 0 0" size="0.02" material="arm1" mass="0"/>
      <site name="hand_1" pos="0 0 0" size="0.03" rgba="0.1 0.1 0.6 1"/>
      <!-- Follows the robot's centre of mass at a fixed world offset (the default video view),
           level with the middle of the swing, so the line and the lowest body point both fit. -->
      <camera name="track" mode="trackcom" pos="0.35 -3.4 0.05" xyaxes="1 0 0 0 0 1" fovy="45"/>
      <!-- Arm 2: hinged at the shoulder, hand 2 at its far end. -->
      <body name="arm_2" pos="0.5 0 0">
        <joint name="theta2"/>
        <inertial pos="0.25 0 0" mass="1.2" diaginertia="0.0005 0.025 0.025"/>
        <geom name="arm_2" type="capsule" fromto="0 0 0 0.5 0 0" size="0.02" material="arm2" mass="0"/>
        <site name="hand_2" pos="0.5 0 0" size="0.03" rgba="0.6 0.3 0.05 1"/>
      </body>
      <!-- Body: hinged at the shoulder. -->
      <body name="body" pos="0.5 0 0">
        <joint name="theta3" limited="false"/>
        <inertial pos="0.25 0 0" mass="3.0" diaginertia="0.001 0.0625 0.0625"/>
        <geom name="body" type="capsule" fromto="0 0 0 0.5 0 0" size="0.05" material="body" mass="0"/>
        <site name="shoulder" pos="0 0 0" size="0.035" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <connect name="grasp_1" body1="arm_1" body2="line" anchor="0 0 0" active="true"/>
    <connect name="grasp_2" body1="arm_2" body2="line" anchor="0.5 0 0" active="false"/>
  </equality>

  <tendon>
    <fixed name="pivot_2" damping="0"><joint joint="theta1" coef="1"/><joint joint="theta2" coef="1"/></fixed>
    <fixed name="body_2" damping="0"><joint joint="theta3" coef="1"/><joint joint="theta2" coef="-1"/></fixed>
  </tendon>

  <actuator>
    <motor name="shoulder" joint="theta2" gear="1" ctrlrange="-30 30"/>
  </actuator>

  <!-- Grasp spacings the robot brachiates at (m), measured with swing-rti at fixed spacings
       (docs/robots/brachiation.md, "Obstacles on the line"): the travelling controller's swing
       library spans it, and an obstacle layout is refused when no spacing in it bridges a gap. -->
  <custom>
    <numeric name="reachable_spacing" data="0.4 0.9"/>
  </custom>

  <sensor>
    <actuatorfrc name="shoulder_torque" actuator="shoulder"/>
    <framepos name="hand_1" objtype="site" objname="hand_1"/>
    <framepos name="hand_2" objtype="site" objname="hand_2"/>
  </sensor>
</mujoco>
