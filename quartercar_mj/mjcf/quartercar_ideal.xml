<!-- Idealized quarter car of ARL-TR-5524 (section 3): two masses on vertical slides,
     suspension spring/damper and active actuator on one fixed tendon between them,
     and a point-follower tire: a spring/damper tendon between the hub and a road slide
     (road_z) under it. The simulator moves the road slide: before a physics step it
     sets its height and rate so that the road follows the step's line (exact mean and
     mean rate), and MuJoCo integrates it; its huge armature keeps the tire force from
     slowing it. Gravity is off as in the report; all displacements are from static
     equilibrium. Numbers here are placeholders: quartercar_mj.plants.ideal sets every
     vehicle parameter by name through MjSpec. -->
<mujoco model="quartercar_ideal">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0"/>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
  </default>

  <worldbody>
    <body name="chassis" pos="0 0 0.9">
      <joint name="chassis_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="288.9" diaginertia="1 1 1"/>
      <geom name="chassis_box" type="box" size="0.35 0.25 0.08" rgba="0.25 0.45 0.75 1"/>
      <site name="chassis_imu" pos="0 0 0"/>
      <site name="susp_top" pos="0 0 -0.08"/>
    </body>
    <body name="hub" pos="0 0 0.3">
      <joint name="hub_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="28.58" diaginertia="1 1 1"/>
      <geom name="wheel" type="cylinder" size="0.3 0.1" euler="1.5707963 0 0" rgba="0.15 0.15 0.15 1"/>
      <site name="hub_imu" pos="0 0 0"/>
      <site name="susp_bottom" pos="0 0 0.1"/>
    </body>
    <!-- The road under the tire, prescribed in time: a kinematic slide (armature 1e12 kg:
         a 1e6 N tire force changes its rate by 1e-8 m/s over a 10 ms tick). -->
    <body name="road" pos="0 0 0">
      <joint name="road_z" type="slide" axis="0 0 1" armature="1e12"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
    </body>
  </worldbody>

  <tendon>
    <!-- length = z_s - z_u: the suspension deflection; spring, damper and actuator act on it. -->
    <fixed name="suspension" stiffness="19960" damping="816.46" springlength="0">
      <joint joint="chassis_z" coef="1"/>
      <joint joint="hub_z" coef="-1"/>
    </fixed>
    <!-- length = z_u - z_r: the tire deflection; the tire's spring and damper act on it. -->
    <fixed name="tire" stiffness="155900" damping="0" springlength="0">
      <joint joint="hub_z" coef="1"/>
      <joint joint="road_z" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="actuator" tendon="suspension" gear="1" ctrlrange="-15000 15000" forcerange="-15000 15000"/>
  </actuator>

  <sensor>
    <jointpos name="z_s" joint="chassis_z"/>
    <jointvel name="zd_s" joint="chassis_z"/>
    <accelerometer name="chassis_acc" site="chassis_imu"/>
    <jointpos name="z_u" joint="hub_z"/>
    <jointvel name="zd_u" joint="hub_z"/>
    <accelerometer name="hub_acc" site="hub_imu"/>
    <tendonpos name="susp_defl" tendon="suspension"/>
    <actuatorfrc name="force" actuator="actuator"/>
  </sensor>
</mujoco>
