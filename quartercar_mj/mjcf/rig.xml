<!-- 2-DOF laboratory suspension test rig (ARL-TR-5524 section 8, figure 22).

     A static frame (base plate, two columns, crosshead) carries three vertical slides:

     shaker_z   the road-shaker platform, driven by a position servo with velocity,
                acceleration and load feedforward (actuators shaker_pos, shaker_vel and
                shaker_ff, whose summed force the
                joint clamps at the shaker's force limit, actuatorfrcrange) and held in
                its stroke by end stops (joint range);
     hub_z      the unsprung carriage (mass stack) with the tire on the platform;
     chassis_z  the sprung carriage (mass stack) above it.

     The carriages run on the columns' guides with Coulomb friction (frictionloss) and
     end stops (joint ranges). The tire spring/damper acts on the fixed tendon "tire"
     (hub_z - shaker_z); suspension spring, damper, the saturating active actuator and
     the suspension stroke's end stops (tendon range) on the tendon "suspension"
     (chassis_z - hub_z), with the idealized model's element and sensor names, so the
     stepping loop and every controller drive the rig unchanged.

     Gravity is on. Numbers here are placeholders: quartercar_mj.rig sets masses,
     rates, strokes, friction and servo gains by name through MjSpec from a RigSpec and
     preloads the springs so that qpos = 0 is the static equilibrium. -->
<mujoco model="quartercar_rig">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="frame">
      <geom type="box" rgba="0.55 0.57 0.6 1"/>
    </default>
    <default class="guide">
      <!-- Linear bearings on the columns: Coulomb friction with a stiff regularization,
           so below break-away a carriage creeps at well under 1 mm/s; stiff end stops
           (time constant 4 ms, twice the refsafe minimum of 2 physics steps at 1 ms). -->
      <joint type="slide" axis="0 0 1" frictionloss="20" solreffriction="0.005 1"
             solimpfriction="0.99 0.999 0.001 0.5 2" limited="true" solreflimit="0.004 1"/>
    </default>
  </default>

  <worldbody>
    <body name="frame">
      <geom name="frame_base" class="frame" size="0.8 0.4 0.05" pos="0 0 -0.05"/>
      <geom name="frame_column_left" class="frame" size="0.05 0.05 1.1" pos="-0.65 0 1.1"/>
      <geom name="frame_column_right" class="frame" size="0.05 0.05 1.1" pos="0.65 0 1.1"/>
      <geom name="frame_crosshead" class="frame" size="0.8 0.1 0.06" pos="0 0 2.26"/>
    </body>

    <body name="shaker" pos="0 0 0.2">
      <joint name="shaker_z" type="slide" axis="0 0 1" range="-0.125 0.125" solreflimit="0.004 1" actuatorfrcrange="-25000 25000"/>
      <inertial pos="0 0 0" mass="40" diaginertia="1 1 1"/>
      <geom name="shaker_platform" type="box" size="0.35 0.3 0.04" pos="0 0 -0.04" rgba="0.8 0.3 0.2 1"/>
      <geom name="shaker_ram" type="cylinder" size="0.06 0.08" pos="0 0 -0.16" rgba="0.7 0.7 0.72 1"/>
      <site name="shaker_imu" pos="0 0 0"/>
    </body>

    <body name="hub" pos="0 0 0.5">
      <joint name="hub_z" class="guide" range="-0.15 0.15"/>
      <inertial pos="0 0 0" mass="28.58" diaginertia="1 1 1"/>
      <geom name="wheel" type="cylinder" size="0.3 0.1" euler="1.5707963 0 0" rgba="0.15 0.15 0.15 1"/>
      <geom name="hub_carriage" type="box" size="0.6 0.08 0.04" rgba="0.85 0.35 0.3 1"/>
      <geom name="hub_stack" type="box" size="0.1 0.1 0.06" pos="0.42 0 0.1" rgba="0.4 0.4 0.4 1"/>
      <site name="hub_imu" pos="0 0 0"/>
    </body>

    <body name="chassis" pos="0 0 1.25">
      <joint name="chassis_z" class="guide" range="-0.2 0.2"/>
      <inertial pos="0 0 0" mass="250" diaginertia="1 1 1"/>
      <geom name="chassis_box" type="box" size="0.6 0.1 0.05" rgba="0.25 0.45 0.75 1"/>
      <geom name="chassis_stack" type="box" size="0.25 0.18 0.12" pos="0 0 0.17" rgba="0.4 0.4 0.4 1"/>
      <site name="chassis_imu" pos="0 0 0"/>
    </body>
  </worldbody>

  <tendon>
    <!-- length = z_u - z_p: the tire deflection (negative when compressed). -->
    <fixed name="tire" stiffness="155900" damping="0" springlength="0">
      <joint joint="hub_z" coef="1"/>
      <joint joint="shaker_z" coef="-1"/>
    </fixed>
    <!-- length = z_s - z_u: the suspension deflection; its range is the suspension stroke. -->
    <fixed name="suspension" stiffness="19960" damping="816.46" springlength="0" limited="true" range="-0.1 0.1"
           solreflimit="0.004 1">
      <joint joint="chassis_z" coef="1"/>
      <joint joint="hub_z" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <motor name="actuator" tendon="suspension" gear="1" ctrlrange="-15000 15000" forcerange="-5000 5000"/>
    <!-- Shaker servo: kp (z_ref - z_p) + kv (zd_ref - zd_p); ctrl = reference height, rate. -->
    <position name="shaker_pos" joint="shaker_z" kp="2.5e6"/>
    <velocity name="shaker_vel" joint="shaker_z" kv="2.8e4"/>
    <!-- Servo feedforward: acceleration (platform mass times the reference's) and the
         measured tire load; RigPlant sets it every physics step. -->
    <motor name="shaker_ff" joint="shaker_z" gear="1"/>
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
    <jointpos name="z_p" joint="shaker_z"/>
    <jointvel name="zd_p" joint="shaker_z"/>
    <accelerometer name="shaker_acc" site="shaker_imu"/>
    <jointactuatorfrc name="shaker_force" joint="shaker_z"/>
    <tendonpos name="tire_defl" tendon="tire"/>
    <tendonvel name="tire_defl_rate" tendon="tire"/>
  </sensor>
</mujoco>
