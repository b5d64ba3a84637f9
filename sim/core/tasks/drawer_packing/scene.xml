<!-- Drawer packing: a cabinet with one drawer, opened towards the robot, a distractor inside
     it and the target can on the table. The drawer slides on a joint (0 closed, 0.16 open);
     the cabinet's top panel (underside at z 0.10) stops anything standing higher than the
     0.08 m above the drawer floor, so a can left on top of the distractor jams the closing.
     task.py places the cabinet, chooses the distractor and the target per config. -->
<mujoco model="drawer_packing">
  <option timestep="0.002" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="1024"/>
  </visual>
  <default>
    <default class="wood">
      <geom type="box" rgba="0.72 0.6 0.45 1" friction="0.5 0.01 0.001"/>
    </default>
    <default class="item">
      <geom friction="1.0 0.01 0.001" condim="4"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 0 1.5" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light pos="-0.3 -0.8 1.2" dir="0.5 0.6 -0.6" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.05" rgba="0.8 0.8 0.82 1"/>
    <body name="table" pos="0.55 0 -0.02">
      <geom name="table_top" type="box" size="0.4 0.6 0.02" rgba="0.5 0.5 0.52 1" friction="0.8 0.01 0.001"/>
      <geom name="table_leg" type="box" pos="0 0 -0.37" size="0.05 0.05 0.35" rgba="0.4 0.4 0.4 1"/>
    </body>
    <site name="robot_base" pos="0 0 0"/>
    <body name="workspace_centre" pos="0.55 0 0.02"/>
    <camera name="scene" pos="1.1 -0.62 0.62" mode="targetbody" target="workspace_centre" fovy="42"/>

    <body name="cabinet" pos="0.68 0 0">
      <geom class="wood" name="cabinet_top" pos="0 0 0.11" size="0.12 0.125 0.01"/>
      <geom class="wood" name="cabinet_left" pos="0 0.115 0.06" size="0.12 0.01 0.06"/>
      <geom class="wood" name="cabinet_right" pos="0 -0.115 0.06" size="0.12 0.01 0.06"/>
      <geom class="wood" name="cabinet_back" pos="0.115 0 0.06" size="0.005 0.105 0.06"/>
      <geom class="wood" name="cabinet_bottom" pos="0 0 0.004" size="0.12 0.105 0.004"/>
      <body name="drawer" pos="0 0 0">
        <joint name="drawer_slide" type="slide" axis="-1 0 0" range="0 0.16" damping="8"
               frictionloss="10" armature="0.5"/>
        <geom class="wood" name="drawer_bottom" pos="0 0 0.015" size="0.11 0.1 0.005" rgba="0.85 0.78 0.65 1" mass="0.3"/>
        <geom class="wood" name="drawer_left" pos="0 0.095 0.055" size="0.11 0.005 0.035" mass="0.1"/>
        <geom class="wood" name="drawer_right" pos="0 -0.095 0.055" size="0.11 0.005 0.035" mass="0.1"/>
        <geom class="wood" name="drawer_back" pos="0.105 0 0.055" size="0.005 0.1 0.035" mass="0.1"/>
        <geom class="wood" name="drawer_front" pos="-0.125 0 0.06" size="0.008 0.103 0.05" rgba="0.6 0.45 0.3 1" mass="0.2"/>
        <geom name="drawer_handle" type="box" pos="-0.145 0 0.065" size="0.012 0.05 0.008" rgba="0.3 0.3 0.3 1" mass="0.05"/>
      </body>
    </body>

    <body name="distractor" pos="0.48 0 0.06">
      <freejoint/>
      <geom class="item" name="distractor" type="box" size="0.05 0.03 0.035" rgba="0.85 0.55 0.2 1" mass="0.6"/>
    </body>
    <body name="target" pos="0.4 -0.25 0.03">
      <freejoint/>
      <geom class="item" name="target" type="box" size="0.045 0.025 0.03" rgba="0.25 0.4 0.75 1" mass="0.2"/>
    </body>
  </worldbody>
</mujoco>
