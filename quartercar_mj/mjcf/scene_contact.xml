<!-- Scene for the contact-tire quarter car: the model plus light. The road geometry
     (boxes for a curb, a heightfield for other profiles) is added per run by
     quartercar_mj.contact from the road profile, under the class "road". -->
<mujoco model="quartercar_contact_scene">
  <include file="quartercar_contact.xml"/>
  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>
  <worldbody>
    <light name="sun" pos="0 -3 4" dir="0 0.6 -0.8" directional="true"/>
  </worldbody>
</mujoco>
