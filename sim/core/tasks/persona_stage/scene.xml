<!-- The persona stage: a small cafe, the persona robot standing by the counter and facing the
     room (+x), people in front of it. Nothing here collides with the robot: the people are
     mocap bodies added by task.py and the furniture is out of the arms' reach. -->
<mujoco model="persona_stage">
  <option timestep="0.002"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/>
  </visual>
  <asset>
    <texture name="floor" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.62 0.48 0.34" rgb2="0.56 0.42 0.3"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="wall" rgba="0.93 0.9 0.84 1"/>
    <material name="wood" rgba="0.45 0.3 0.18 1"/>
    <material name="metal" rgba="0.35 0.35 0.38 1"/>
  </asset>
  <default>
    <geom contype="0" conaffinity="0" group="2"/>
  </default>
  <worldbody>
    <light pos="1.5 0 3.2" dir="0 0 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
    <light pos="3.5 -2 2.8" dir="-0.5 0.4 -1" diffuse="0.25 0.25 0.25" castshadow="false"/>
    <geom name="floor" type="plane" size="4 4 0.05" pos="2 0 0" material="floor"/>
    <geom name="wall_back" type="box" size="0.05 3.6 1.4" pos="-1.5 0 1.4" material="wall"/>
    <geom name="wall_left" type="box" size="3.6 0.05 1.4" pos="2 3.6 1.4" material="wall"/>
    <geom name="wall_right" type="box" size="0.8 0.05 1.4" pos="-0.7 -3.6 1.4" material="wall"/>
    <geom name="wall_front" type="box" size="0.05 3.6 1.4" pos="5.6 0 1.4" material="wall"/>
    <geom name="counter" type="box" size="0.3 1.6 0.5" pos="-1.0 1.4 0.5" material="wood"/>
    <geom name="counter_top" type="box" size="0.33 1.63 0.02" pos="-1.0 1.4 1.02" material="metal"/>
    <geom name="menu_board" type="box" size="0.02 0.7 0.4" pos="-1.43 -0.9 1.8" rgba="0.15 0.2 0.18 1"/>
    <body name="table_0" pos="3.4 2.4 0">
      <geom type="cylinder" size="0.4 0.02" pos="0 0 0.74" material="wood"/>
      <geom type="cylinder" size="0.04 0.36" pos="0 0 0.37" material="metal"/>
      <geom type="box" size="0.2 0.2 0.22" pos="0.6 0 0.22" material="wood"/>
    </body>
    <body name="table_1" pos="4.6 -1.8 0">
      <geom type="cylinder" size="0.4 0.02" pos="0 0 0.74" material="wood"/>
      <geom type="cylinder" size="0.04 0.36" pos="0 0 0.37" material="metal"/>
      <geom type="box" size="0.2 0.2 0.22" pos="0 -0.6 0.22" material="wood"/>
    </body>
    <site name="robot_base" pos="0 0 0.974"/>
    <body name="stage_centre" pos="1.3 0.2 0.9"/>
    <camera name="scene" pos="2.4 -3.3 2.2" mode="targetbody" target="stage_centre" fovy="60"/>
    <camera name="front" pos="1.5 -0.35 1.35" xyaxes="0.23 0.97 0 -0.16 0.04 0.99" fovy="45"/>
  </worldbody>
</mujoco>
