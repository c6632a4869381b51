<mujoco model="tactile_scene">
  <!-- Workcell: floor, robot pedestal, lights, cameras. tactile_envs/sim/scene.py attaches the WAM
       at robot_mount (its base frame 0, at the shoulder), the table (table.xml) at table_mount and
       the object at its pose on the table. Table top at z = 0.70 m; shoulder at z = 0.86 m. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal"/>
  <visual>
    <global offwidth="1600" offheight="1200" azimuth="150" elevation="-25"/>
    <quality shadowsize="4096" offsamples="8"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <map znear="0.01"/>
  </visual>
  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.82 0.86 0.9" rgb2="0.35 0.4 0.46"
             width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.55 0.57 0.6" rgb2="0.45 0.47 0.5"
             width="512" height="512"/>
    <material name="floor" texture="floor" texrepeat="8 8" reflectance="0.05"/>
    <material name="pedestal" rgba="0.3 0.32 0.36 1"/>
  </asset>
  <default>
    <default class="env">
      <geom contype="2" conaffinity="1" condim="3" friction="0.9 0.005 0.0001"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="1.2 -1.0 2.6" dir="-0.4 0.35 -1" diffuse="0.75 0.75 0.72"
           specular="0.2 0.2 0.2" castshadow="true"/>
    <light name="fill" pos="-0.8 1.2 2.2" dir="0.4 -0.5 -1" diffuse="0.3 0.3 0.32"
           castshadow="false"/>
    <geom name="floor" class="env" type="plane" size="3 3 0.05" material="floor"/>
    <geom name="pedestal" class="env" type="box" size="0.16 0.16 0.257" pos="0 0 0.257"
          material="pedestal"/>
    <site name="robot_mount" pos="0 0 0.86" size="0.01" group="4"/>
    <site name="table_mount" pos="0.62 0 0" size="0.01" group="4"/>
    <camera name="overview" pos="1.9 -1.35 1.55" xyaxes="0.657 0.754 0 -0.243 0.212 0.947" fovy="40"/>
    <camera name="closeup" pos="1.0 -0.6 1.02" xyaxes="0.768 0.64 0 -0.188 0.226 0.956" fovy="45"/>
  </worldbody>
</mujoco>
