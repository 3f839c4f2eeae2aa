<!--
  Spatial 6-cable robot of Ghasemi (2011), "Application of Linear Model Predictive Control and
  Input-Output Linearization to Constrained Control of 3D Cable Robots", sections 2-3, Table 1.

  Units: metres, kilograms, seconds, newtons, radians.

  Geometry is Table 1 of the paper, row by row: cable i runs from the base anchor a_i (site
  anchor_i, world frame) to the platform point b_i (site attach_i, platform frame).
  The paper gives no platform mass or inertia. Chosen here (README, "Parameters the papers
  leave out"): m = 10 kg, inertia diag(0.42, 0.42, 0.83) kg m^2 about the centre of mass,
  which sits at the origin of the b_i frame.

  Each cable is a spatial tendon; a motor on it with gear="-1" turns a control u >= 0 into a
  pull of u newtons along the cable (a positive tendon force would push). ctrlrange="0 umax"
  keeps the cable from pushing; umax = 100 N is the default tension limit.
-->
<mujoco model="cable_robot">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="120" elevation="-20"/>
    <quality shadowsize="4096"/>
    <map znear="0.01"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.77"
             width="512" height="512"/>
    <material name="floor" texture="grid" texrepeat="6 6" reflectance="0.05"/>
    <material name="frame" rgba="0.35 0.38 0.42 1"/>
    <material name="platform" rgba="0.15 0.45 0.75 1"/>
    <material name="cable" rgba="0.85 0.35 0.1 1"/>
  </asset>

  <default>
    <geom contype="0" conaffinity="0"/>
    <site size="0.025" rgba="0.9 0.9 0.1 1"/>
    <tendon width="0.006" material="cable"/>
    <motor gear="-1" ctrlrange="0 100"/>
  </default>

  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" diffuse="0.8 0.8 0.8" castshadow="true"/>
    <light pos="3 -3 5" dir="-1 1 -1" diffuse="0.4 0.4 0.4" castshadow="false"/>
    <geom name="floor" type="plane" size="4 4 0.05" material="floor"/>

    <!-- Posts carrying the three anchor pairs (visual only). -->
    <geom name="post_12" type="cylinder" fromto="1.1547 -2 0 1.1547 -2 3" size="0.04" material="frame"/>
    <geom name="post_34" type="cylinder" fromto="1.1547 2 0 1.1547 2 3" size="0.04" material="frame"/>
    <geom name="post_56" type="cylinder" fromto="-2.309 0 0 -2.309 0 3" size="0.04" material="frame"/>

    <!-- Base anchors a_i (Table 1), world frame. -->
    <site name="anchor_1" pos="1.1547 -2 3"/>
    <site name="anchor_2" pos="1.1547 -2 3"/>
    <site name="anchor_3" pos="1.1547 2 3"/>
    <site name="anchor_4" pos="1.1547 2 3"/>
    <site name="anchor_5" pos="-2.309 0 3"/>
    <site name="anchor_6" pos="-2.309 0 3"/>

    <camera name="workspace" pos="4.2 -4.2 3.2" xyaxes="0.707 0.707 0 -0.196 0.196 0.961" fovy="55"/>
    <camera name="top" pos="0 0 7.5" xyaxes="1 0 0 0 1 0" fovy="55"/>

    <!-- Platform: free body, centre of mass at the origin of the b_i frame. -->
    <body name="platform" pos="-0.1 -0.1 1.5">
      <freejoint name="platform"/>
      <inertial pos="0 0 0" mass="10" diaginertia="0.42 0.42 0.83"/>
      <geom name="plate" type="cylinder" size="0.58 0.02" material="platform" mass="0"/>
      <geom name="marker_x" type="capsule" fromto="0 0 0.03 0.3 0 0.03" size="0.015"
            rgba="0.85 0.1 0.1 1" mass="0"/>
      <!-- Platform points b_i (Table 1), platform frame. -->
      <site name="attach_1" pos="-0.2887 -0.5 0"/>
      <site name="attach_2" pos="0.5774 0 0"/>
      <site name="attach_3" pos="0.5774 0 0"/>
      <site name="attach_4" pos="-0.2887 0.5 0"/>
      <site name="attach_5" pos="-0.2887 0.5 0"/>
      <site name="attach_6" pos="-0.2887 -0.5 0"/>
    </body>
  </worldbody>

  <tendon>
    <spatial name="cable_1"><site site="anchor_1"/><site site="attach_1"/></spatial>
    <spatial name="cable_2"><site site="anchor_2"/><site site="attach_2"/></spatial>
    <spatial name="cable_3"><site site="anchor_3"/><site site="attach_3"/></spatial>
    <spatial name="cable_4"><site site="anchor_4"/><site site="attach_4"/></spatial>
    <spatial name="cable_5"><site site="anchor_5"/><site site="attach_5"/></spatial>
    <spatial name="cable_6"><site site="anchor_6"/><site site="attach_6"/></spatial>
  </tendon>

  <!-- Control = cable tension in N; 0 <= u <= umax (ctrlrange upper bound). -->
  <actuator>
    <motor name="tension_1" tendon="cable_1"/>
    <motor name="tension_2" tendon="cable_2"/>
    <motor name="tension_3" tendon="cable_3"/>
    <motor name="tension_4" tendon="cable_4"/>
    <motor name="tension_5" tendon="cable_5"/>
    <motor name="tension_6" tendon="cable_6"/>
  </actuator>

  <sensor>
    <actuatorfrc name="tension_1" actuator="tension_1"/>
    <actuatorfrc name="tension_2" actuator="tension_2"/>
    <actuatorfrc name="tension_3" actuator="tension_3"/>
    <actuatorfrc name="tension_4" actuator="tension_4"/>
    <actuatorfrc name="tension_5" actuator="tension_5"/>
    <actuatorfrc name="tension_6" actuator="tension_6"/>
    <!-- Cable lengths as the winch encoders measure them (m); their faults (noise, bias,
         resolution) are plant settings, applied by the robot adapter. -->
    <tendonpos name="length_1" tendon="cable_1"/>
    <tendonpos name="length_2" tendon="cable_2"/>
    <tendonpos name="length_3" tendon="cable_3"/>
    <tendonpos name="length_4" tendon="cable_4"/>
    <tendonpos name="length_5" tendon="cable_5"/>
    <tendonpos name="length_6" tendon="cable_6"/>
  </sensor>
</mujoco>
