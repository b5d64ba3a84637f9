<!-- Plug insertion: a power strip on the table and chargers to plug into it.
     The strip's sockets are built by task.py (2 or 3, placement per config); chargers are
     defined here. Geometry (metres): socket holes 0.016 x 0.024, 0.025 deep, top at z 0.03;
     prongs 0.010 x 0.016 x 0.025. The rectangular charger's head carries a flap 0.063 above
     the strip that reaches over the next socket: inserted first, it blocks that socket from
     above; inserted after a low charger, the flap passes over it (the order dependence of
     Fig. B.1 comes from this geometry, not from a rule). -->
<mujoco model="plug_insertion">
  <option timestep="0.002" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="1024"/>
  </visual>
  <default>
    <default class="strip">
      <geom type="box" friction="0.6 0.01 0.001" condim="3"/>
    </default>
    <default class="charger">
      <geom friction="1.2 0.01 0.001" condim="4" density="800"/>
    </default>
    <default class="prong">
      <geom type="box" size="0.005 0.008 0.0125" pos="0 0 0.0125" rgba="0.75 0.75 0.7 1"
            friction="0.3 0.01 0.001" density="3000"/>
    </default>
  </default>
  <worldbody>
    <light pos="0.5 0 1.5" dir="0 0 -1" diffuse="0.8 0.8 0.8"/>
    <light pos="-0.3 -0.8 1.2" dir="0.5 0.6 -0.6" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.05" rgba="0.8 0.8 0.82 1"/>
    <body name="table" pos="0.55 0 -0.02">
      <geom name="table_top" type="box" size="0.4 0.6 0.02" rgba="0.55 0.45 0.35 1"/>
      <geom name="table_leg" type="box" pos="0 0 -0.37" size="0.05 0.05 0.35" rgba="0.4 0.4 0.4 1"/>
    </body>
    <site name="robot_base" pos="0 0 0"/>
    <body name="workspace_centre" pos="0.55 0 0.02"/>
    <camera name="scene" pos="1.1 -0.62 0.62" mode="targetbody" target="workspace_centre" fovy="42"/>

    <body name="charger_small" pos="0.45 -0.2 0.001">
      <freejoint/>
      <geom class="prong" name="charger_small_prong"/>
      <geom class="charger" name="charger_small" type="box" size="0.015 0.015 0.015"
            pos="0 0 0.04" rgba="0.95 0.95 0.95 1"/>
    </body>
    <body name="charger_round" pos="0.45 0 0.001">
      <freejoint/>
      <geom class="prong" name="charger_round_prong"/>
      <geom class="charger" name="charger_round" type="cylinder" size="0.017 0.015"
            pos="0 0 0.04" rgba="0.2 0.2 0.22 1"/>
    </body>
    <body name="charger_rectangular" pos="0.45 0.2 0.001">
      <freejoint/>
      <geom class="prong" name="charger_rectangular_prong"/>
      <geom class="charger" name="charger_rectangular" type="box" size="0.018 0.022 0.0245"
            pos="0 0 0.0495" rgba="0.15 0.35 0.75 1"/>
      <geom class="charger" name="charger_rectangular_flap" type="box" size="0.018 0.03 0.008"
            pos="0 0.05 0.066" rgba="0.15 0.35 0.75 1"/>
    </body>
  </worldbody>
</mujoco>
