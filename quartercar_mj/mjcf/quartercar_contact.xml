<!-- Contact-tire quarter car: a wheel of real radius rolling over road geometry.

     A carriage on a horizontal slide (carriage_x) carries the car forward. Its huge
     armature makes it a flywheel that coasts at the speed it is started with: the
     horizontal contact impulses at a curb change its speed by ~1e-5 m/s, and, unlike a
     velocity servo, it needs no implicit integrator, so the model runs under RK4 like
     the idealized one. On the carriage, the chassis and the hub ride vertical slides;
     suspension spring, damper and actuator act on the same fixed tendon as in the
     idealized model.

     The tire (rigid-wheel variant, the default of this file): a rigid ring (a sphere of
     the wheel radius, whose x-z section is the wheel's circle) on a vertical slide under
     the hub. The slide's spring and damper are the tire's vertical k_u, c_u; the ring's
     contact with the road is stiff, so the ring's centre follows the envelope of a rigid
     circle over the road and the tire spring sees that envelope as its input. The ring
     is light (1 % of the unsprung mass, added to it, below the spring).
     For the enveloping variant quartercar_mj.contact removes the ring and fans radial
     springs out of the hub (sites tread_NN), whose lengths are ray-cast against the road
     every step; it also adds the road geometry (class "road").

     Gravity is on. Numbers here are placeholders: quartercar_mj.contact sets every
     vehicle parameter by name through MjSpec and places the bodies so that qpos = 0 is
     the static equilibrium. -->
<mujoco model="quartercar_contact">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <default>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="tread">
      <!-- Stiff frictionless contact (condim 1): the road pushes along the normal only,
           so the wheel needs no spin to roll over it. -->
      <geom contype="1" conaffinity="0" condim="1" priority="1" solref="0.002 1"
            solimp="0.99 0.999 0.001 0.5 2" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="road">
      <!-- group 3: the enveloping tire casts its springs against this group only. -->
      <geom type="box" contype="0" conaffinity="1" condim="1" group="3" rgba="0.55 0.55 0.5 1"/>
    </default>
  </default>

  <worldbody>
    <body name="carriage" pos="0 0 0">
      <joint name="carriage_x" type="slide" axis="1 0 0" armature="1e7"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <body name="chassis" pos="0 0 1.0">
        <joint name="chassis_z" type="slide" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="288.9" diaginertia="1 1 1"/>
        <geom name="chassis_box" type="box" size="0.35 0.25 0.08" rgba="0.25 0.45 0.75 1"/>
        <site name="chassis_imu" pos="0 0 0"/>
      </body>
      <body name="hub" pos="0 0 0.3">
        <joint name="hub_z" type="slide" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="28.58" diaginertia="1 1 1"/>
        <geom name="wheel" type="cylinder" size="0.3 0.1" euler="1.5707963 0 0" rgba="0.15 0.15 0.15 0.4"/>
        <site name="hub_imu" pos="0 0 0"/>
        <body name="tire_ring" pos="0 0 0">
          <joint name="tire_z" type="slide" axis="0 0 1" stiffness="155900" damping="0"/>
          <inertial pos="0 0 0" mass="0.2858" diaginertia="0.01 0.01 0.01"/>
          <geom name="tire" class="tread" type="sphere" size="0.3"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- length = z_s - z_u: the suspension deflection; spring, damper and actuator act on it. -->
    <fixed name="suspension" stiffness="19960" damping="816.46" springlength="0">
      <joint joint="chassis_z" coef="1"/>
      <joint joint="hub_z" coef="-1"/>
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
    <!-- Net force of every contact on the wheel (hub subtree), global frame: tire load. -->
    <contact name="tire_contact" subtree1="hub" data="found force" reduce="netforce"/>
    <jointvel name="speed" joint="carriage_x"/>
  </sensor>
</mujoco>
