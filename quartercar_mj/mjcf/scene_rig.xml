<!-- Scene for the 2-DOF test rig: the model plus light and the laboratory floor. -->
<mujoco model="quartercar_rig_scene">
  <include file="rig.xml"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <worldbody>
    <light name="sun" pos="0 -3 4" dir="0 0.6 -0.8" directional="true"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.1" rgba="0.6 0.6 0.55 1"/>
  </worldbody>
</mujoco>
