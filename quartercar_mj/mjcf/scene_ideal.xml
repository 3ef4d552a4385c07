<!-- Scene for the idealized quarter car: the model plus light and a visual ground.
     The road itself is not geometry here: the point-follower tire reads its height. -->
<mujoco model="quartercar_ideal_scene">
  <include file="quartercar_ideal.xml"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <worldbody>
    <light name="sun" pos="0 -3 4" dir="0 0.6 -0.8" directional="true"/>
    <geom name="ground" type="plane" size="5 2 0.1" rgba="0.6 0.6 0.55 1"/>
  </worldbody>
</mujoco>
