<!--
  auv_mj default vehicle in open water. Open with no project code:
      python -m mujoco.viewer --mjcf models/auv/scene.xml
  auv.xml is generated from params.toml (`auv-mj build-model`); this file holds no vehicle
  numbers (the headlight, the sun and the "chase" camera are in auv.xml too, so that
  renders of the vehicle alone are lit). MuJoCo alone knows no water here: buoyancy, added mass, drag and the screw's
  thrust come from auv_mj's hooks (auv_mj.hooks), so in a bare viewer the vehicle sinks.
-->
<mujoco model="auv scene">
  <include file="auv.xml"/>

  <statistic center="-0.4 0 -5" extent="2.2" meansize="0.05"/>

  <visual>
    <rgba haze="0.05 0.25 0.35 1"/>
    <global azimuth="150" elevation="-20"/>
    <map znear="0.01" zfar="200" fogstart="8" fogend="40"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.10 0.35 0.50" rgb2="0.0 0.05 0.10" width="512" height="3072"/>
    <texture type="2d" name="seabed" builtin="checker" mark="edge" rgb1="0.55 0.50 0.38" rgb2="0.50 0.45 0.33"
      markrgb="0.4 0.4 0.3" width="300" height="300"/>
    <material name="seabed" texture="seabed" texuniform="true" texrepeat="2 2" reflectance="0.05"/>
  </asset>

  <worldbody>
    <geom name="seabed" type="plane" size="0 0 0.05" pos="0 0 -20" material="seabed"/>
  </worldbody>
</mujoco>
