<mujoco model="table">
  <!-- Work table, 0.72 x 0.90 m, top surface at z = 0.70 m above its attachment frame (the floor).
       Attached at the workcell's table_mount site by tactile_envs/sim/scene.py. -->
  <compiler angle="radian"/>
  <asset>
    <material name="wood" rgba="0.62 0.5 0.38 1" specular="0.2"/>
  </asset>
  <default>
    <default class="table">
      <geom type="box" contype="2" conaffinity="1" condim="3" friction="0.9 0.005 0.0001"
            material="wood"/>
    </default>
  </default>
  <worldbody>
    <body name="table" childclass="table">
      <geom name="top" size="0.36 0.45 0.02" pos="0 0 0.68"/>
      <geom name="leg1" size="0.025 0.025 0.33" pos="0.32 0.41 0.33"/>
      <geom name="leg2" size="0.025 0.025 0.33" pos="0.32 -0.41 0.33"/>
      <geom name="leg3" size="0.025 0.025 0.33" pos="-0.32 0.41 0.33"/>
      <geom name="leg4" size="0.025 0.025 0.33" pos="-0.32 -0.41 0.33"/>
      <site name="top_centre" pos="0 0 0.70" size="0.005" group="4"/>
    </body>
  </worldbody>
</mujoco>
