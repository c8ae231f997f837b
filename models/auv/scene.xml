<!--
  auv_mj default vehicle in open water. Open with no project code:
      python -m mujoco.viewer --mjcf models/auv/scene.xml
  auv.xml is generated from params.toml (`auv-mj build-model`); this file holds no vehicle
  numbers. MuJoCo alone knows no water here: buoyancy, added mass, drag and the screw's
  thrust come from auv_mj's hooks (auv_mj.hooks), so in a bare viewer the vehicle sinks.
-->
<mujoco model="auv scene">
  <include file="auv.xml"/>

  <statistic center="-0.4 0 -5" extent="2.2" meansize="0.05"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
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
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true" diffuse="0.5 0.55 0.6"/>
    <geom name="seabed" type="plane" size="0 0 0.05" pos="0 0 -20" material="seabed"/>
    <camera name="chase" mode="trackcom" pos="-3.0 -2.5 0.8" xyaxes="0.64 -0.77 0 0.2 0.17 0.96"/>
  </worldbody>
</mujoco>
