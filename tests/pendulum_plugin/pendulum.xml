<!--
  A 1-DOF pendulum: a 1 kg point-like bob on a massless 0.5 m rod, hinged at the origin about
  y, with a torque motor (|torque| <= 10 N m). Units: metres, kilograms, seconds, N m, rad.
  Test-only robot: it proves that a robot plugs in through cablesim's Robot interface alone.
-->
<mujoco model="pendulum">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="RK4" gravity="0 0 -9.81"/>
  <visual><global offwidth="640" offheight="480"/></visual>
  <worldbody>
    <light pos="0 -2 2" dir="0 1 -1"/>
    <camera name="front" pos="0 -2.5 0" xyaxes="1 0 0 0 0 1"/>
    <body name="rod">
      <joint name="hinge" type="hinge" axis="0 1 0" damping="0.01"/>
      <inertial pos="0 0 -0.5" mass="1" diaginertia="1e-4 1e-4 1e-4"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.01" rgba="0.3 0.6 0.9 1" mass="0"/>
      <site name="tip" pos="0 0 -0.5" size="0.03"/>
    </body>
  </worldbody>
  <actuator><motor name="torque" joint="hinge" ctrlrange="-10 10"/></actuator>
</mujoco>
