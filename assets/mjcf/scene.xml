<!-- neurodob scene: the car on a flat ground plane (the collision surface; road visuals are added by
     neurodob.road_visual when a road is given), a light, a chase and a top-down camera. -->
<mujoco model="neurodob_scene">
  <include file="car.xml"/>

  <option timestep="0.002" integrator="implicitfast" gravity="0 0 -9.81"/>
  <statistic center="0 0 0.5" extent="6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <quality offsamples="0" shadowsize="0"/>
    <global offwidth="1280" offheight="720"/>
    <map znear="0.05" zfar="3000"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.32 0.45 0.28" rgb2="0.30 0.42 0.26"
             width="512" height="512"/>
    <material name="grass" texture="grid" texrepeat="400 400" reflectance="0"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.9 0.95 1"
             width="256" height="256"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 100" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.7 0.7 0.7"/>
    <geom name="ground" type="plane" size="0 0 1" material="grass" contype="0" conaffinity="1"
          condim="1"/>
    <camera name="top" mode="trackcom" target="chassis" pos="0 0 30" xyaxes="1 0 0 0 1 0" fovy="45"/>
  </worldbody>
</mujoco>
