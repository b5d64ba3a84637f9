<!-- Tabletop blocks and bowls: a table in front of the arm, three cubes and three bowls.
     Colours and the instructed pair are set per config by task.py; poses per seed. -->
<mujoco model="tabletop">
  <option timestep="0.002" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="1024"/>
  </visual>
  <default>
    <default class="block">
      <geom type="box" size="0.02 0.02 0.02" mass="0.05" friction="1.2 0.01 0.001" condim="4"/>
    </default>
    <default class="bowl_wall">
      <geom type="box" size="0.006 0.026 0.022" mass="0.02"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 0 1.5" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light pos="-0.3 -0.8 1.2" dir="0.5 0.6 -0.6" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.05" rgba="0.8 0.8 0.82 1"/>
    <body name="table" pos="0.55 0 -0.02">
      <geom name="table_top" type="box" size="0.4 0.6 0.02" rgba="0.62 0.5 0.38 1" friction="1 0.01 0.001"/>
      <geom name="table_leg" type="box" pos="0 0 -0.37" size="0.05 0.05 0.35" rgba="0.4 0.4 0.4 1"/>
    </body>
    <site name="robot_base" pos="0 0 0"/>
    <body name="workspace_centre" pos="0.55 0 0.02"/>
    <camera name="scene" pos="1.1 -0.62 0.62" mode="targetbody" target="workspace_centre" fovy="42"/>

    <body name="block_0" pos="0.5 -0.15 0.02"><freejoint/><geom class="block" name="block_0"/></body>
    <body name="block_1" pos="0.5 0 0.02"><freejoint/><geom class="block" name="block_1"/></body>
    <body name="block_2" pos="0.5 0.15 0.02"><freejoint/><geom class="block" name="block_2"/></body>

    <body name="bowl_0" pos="0.7 -0.2 0.003">
      <freejoint/>
      <geom name="bowl_0" type="cylinder" size="0.06 0.003" mass="0.1"/>
      <geom class="bowl_wall" pos="0.056 0 0.022"/>
      <geom class="bowl_wall" pos="-0.056 0 0.022"/>
      <geom class="bowl_wall" pos="0 0.056 0.022" euler="0 0 1.5708"/>
      <geom class="bowl_wall" pos="0 -0.056 0.022" euler="0 0 1.5708"/>
      <geom class="bowl_wall" pos="0.0396 0.0396 0.022" euler="0 0 0.7854"/>
      <geom class="bowl_wall" pos="-0.0396 -0.0396 0.022" euler="0 0 0.7854"/>
      <geom class="bowl_wall" pos="0.0396 -0.0396 0.022" euler="0 0 -0.7854"/>
      <geom class="bowl_wall" pos="-0.0396 0.0396 0.022" euler="0 0 -0.7854"/>
    </body>
    <body name="bowl_1" pos="0.7 0 0.003">
      <freejoint/>
      <geom name="bowl_1" type="cylinder" size="0.06 0.003" mass="0.1"/>
      <geom class="bowl_wall" pos="0.056 0 0.022"/>
      <geom class="bowl_wall" pos="-0.056 0 0.022"/>
      <geom class="bowl_wall" pos="0 0.056 0.022" euler="0 0 1.5708"/>
      <geom class="bowl_wall" pos="0 -0.056 0.022" euler="0 0 1.5708"/>
      <geom class="bowl_wall" pos="0.0396 0.0396 0.022" euler="0 0 0.7854"/>
      <geom class="bowl_wall" pos="-0.0396 -0.0396 0.022" euler="0 0 0.7854"/>
      <geom class="bowl_wall" pos="0.0396 -0.0396 0.022" euler="0 0 -0.7854"/>
      <geom class="bowl_wall" pos="-0.0396 0.0396 0.022" euler="0 0 -0.7854"/>
    </body>
    <body name="bowl_2" pos="0.7 0.2 0.003">
      <freejoint/>
      <geom name="bowl_2" type="cylinder" size="0.06 0.003" mass="0.1"/>
      <geom class="bowl_wall" pos="0.056 0 0.022"/>
      <geom class="bowl_wall" pos="-0.056 0 0.022"/>
      <geom class="bowl_wall" pos="0 0.056 0.022" euler="0 0 1.5708"/>
      <geom class="bowl_wall" pos="0 -0.056 0.022" euler="0 0 1.5708"/>
      <geom class="bowl_wall" pos="0.0396 0.0396 0.022" euler="0 0 0.7854"/>
      <geom class="bowl_wall" pos="-0.0396 -0.0396 0.022" euler="0 0 0.7854"/>
      <geom class="bowl_wall" pos="0.0396 -0.0396 0.022" euler="0 0 -0.7854"/>
      <geom class="bowl_wall" pos="-0.0396 0.0396 0.022" euler="0 0 -0.7854"/>
    </body>
  </worldbody>
</mujoco>
