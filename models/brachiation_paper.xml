<!--
  The paper-like brachiation robot of the section V scenarios (brachiation-sim1,
  brachiation-sim2): the same three links, joints, grasps and motor as brachiation.xml (read
  that file's header for the conventions), heavier and with a lossy grip, so that the paper's
  qualitative behaviour follows from the physics (docs/robots/brachiation.md, "The paper-like
  robot", derives it; scripts/paper_robot.py prints the figures).

  Units: metres, kilograms, seconds, newton metres, radians.

  The paper gives no lengths, masses or friction. Chosen here:
    arms    0.9 m, 15 kg each, uniform rods (centre of mass 0.45 m, I = m l^2 / 12);
    body    0.5 m, 8 kg, uniform rod hanging from the shoulder;
    Fv      2.4 N m s/rad at the grasping hand's pivot (a gripper on a cable) and at the body
            joint, 0.08 N m s/rad at the shoulder motor joint.
  Why: the free arm's weight acts 0.45 m from the shoulder, m2 g r2 = 66 N m, more than twice
  the motor's 30 N m: the motor can hold the free arm at most 27 deg from hanging, so it
  cannot lift it to the line; the robot has to pump energy by swinging. The pivot friction
  takes that energy back at each swing, so sim 2's fall from the stretched pose does not carry
  the hand to the line ahead on its own.
-->
<mujoco model="brachiation_paper">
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
    <joint type="hinge" axis="0 -1 0" range="-4.18879020479 4.18879020479" damping="2.4"
           solreflimit="0.002 1" solimplimit="0.9999 0.9999 0.001 0.5 2"
           armature="0"/>
    <equality solref="0.002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </default>

  <worldbody>
    <light pos="1 -4 4" dir="0 1 -0.6" diffuse="0.9 0.9 0.9"/>
    <!-- The horizontal line, along x at height 2 m. -->
    <body name="line" pos="0 0 2">
      <geom name="line" type="cylinder" fromto="-4 0 0 80 0 0" size="0.01" material="line"/>
    </body>

    <camera name="side" pos="0.6 -6.5 1.2" xyaxes="1 0 0 0 0 1" fovy="45"/>

    <!-- Arm 1: body frame origin at hand 1, shoulder at x = 0.9. -->
    <body name="arm_1" pos="0 0 2">
      <joint name="root_x" type="slide" axis="1 0 0" limited="false" damping="0"/>
      <joint name="root_z" type="slide" axis="0 0 1" limited="false" damping="0"/>
      <joint name="theta1" limited="false"/>
      <inertial pos="0.45 0 0" mass="15" diaginertia="0.0506 1.0125 1.0125"/>
      <geom name="arm_1" type="capsule" fromto="0 0 0 0.9 0 0" size="0.035" material="arm1" mass="0"/>
      <site name="hand_1" pos="0 0 0" size="0.03" rgba="0.1 0.1 0.6 1"/>
      <!-- Follows the robot's centre of mass at a fixed world offset (the default video view),
           level with the middle of the swing, so the line and the lowest body point both fit. -->
      <camera name="track" mode="trackcom" pos="0.6 -5.6 0.1" xyaxes="1 0 0 0 0 1" fovy="45"/>
      <!-- Arm 2: hinged at the shoulder, hand 2 at its far end. -->
      <body name="arm_2" pos="0.9 0 0">
        <joint name="theta2" damping="0.08"/>
        <inertial pos="0.45 0 0" mass="15" diaginertia="0.0506 1.0125 1.0125"/>
        <geom name="arm_2" type="capsule" fromto="0 0 0 0.9 0 0" size="0.035" material="arm2" mass="0"/>
        <site name="hand_2" pos="0.9 0 0" size="0.03" rgba="0.6 0.3 0.05 1"/>
      </body>
      <!-- Body: hinged at the shoulder. -->
      <body name="body" pos="0.9 0 0">
        <joint name="theta3" limited="false"/>
        <inertial pos="0.25 0 0" mass="8" diaginertia="0.0083 0.1667 0.1667"/>
        <geom name="body" type="capsule" fromto="0 0 0 0.5 0 0" size="0.07" material="body" mass="0"/>
        <site name="shoulder" pos="0 0 0" size="0.035" rgba="0.2 0.2 0.2 1"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <connect name="grasp_1" body1="arm_1" body2="line" anchor="0 0 0" active="true"/>
    <connect name="grasp_2" body1="arm_2" body2="line" anchor="0.9 0 0" active="false"/>
  </equality>

  <tendon>
    <fixed name="pivot_2" damping="0"><joint joint="theta1" coef="1"/><joint joint="theta2" coef="1"/></fixed>
    <fixed name="body_2" damping="0"><joint joint="theta3" coef="1"/><joint joint="theta2" coef="-1"/></fixed>
  </tendon>

  <actuator>
    <motor name="shoulder" joint="theta2" gear="1" ctrlrange="-30 30"/>
  </actuator>

  <sensor>
    <actuatorfrc name="shoulder_torque" actuator="shoulder"/>
    <framepos name="hand_1" objtype="site" objname="hand_1"/>
    <framepos name="hand_2" objtype="site" objname="hand_2"/>
  </sensor>
</mujoco>
