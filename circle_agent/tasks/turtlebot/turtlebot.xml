<!--
  A TurtleBot3 Burger-sized differential-drive robot on a flat floor.

  Dimensions follow the TurtleBot3 Burger specification (ROBOTIS e-Manual):
  wheel radius 0.033 m, wheel separation 0.160 m, footprint 138 x 178 mm,
  height 192 mm, about 1 kg. The robot body frame sits at the midpoint of the
  wheel axle, at wheel-axis height, so its (x, y) is the kinematic centre of
  the unicycle model v = (w_r + w_l) r / 2, omega = (w_r - w_l) r / L.

  The workspace border and the target circle are visual only
  (contype = conaffinity = 0); the circle's segments are added in Python
  because its radius is a task option (see model.py, model_xml).
-->
<mujoco model="turtlebot_circle">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="implicitfast"/>

  <visual>
    <global offwidth="1920" offheight="1920"/>
    <quality shadowsize="2048"/>
    <headlight ambient=".4 .4 .4" diffuse=".8 .8 .8" specular=".1 .1 .1"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1=".16 .22 .28" rgb2=".2 .27 .34"
             width="512" height="512" mark="edge" markrgb=".3 .37 .44"/>
    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true" reflectance=".1"/>
    <material name="chassis" rgba=".15 .15 .15 1"/>
    <material name="deck" rgba=".35 .35 .38 1"/>
    <material name="wheel" rgba=".05 .05 .05 1"/>
    <material name="caster" rgba=".6 .6 .6 1"/>
    <material name="front_marker" rgba=".9 .4 .1 1"/>
    <material name="arena" rgba=".9 .9 .9 1"/>
    <material name="target" rgba=".2 .8 .3 1"/>
  </asset>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" mass="0"/>
    </default>
    <default class="wheel">
      <!-- A sphere touches a plane at one point, exactly where a thin wheel does. -->
      <geom type="sphere" size="0.033" mass="0.1" material="wheel" friction="1.0 0.005 0.0001" condim="3"/>
      <!-- armature: rotor inertia reflected through the servo gearbox; it also keeps
           the stiff velocity servo stable at the 10 ms physics step. -->
      <joint type="hinge" axis="0 1 0" armature="0.005"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 20" dir="0 0 -1" directional="true"/>
    <camera name="top" pos="0 0 26" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <geom name="floor" type="plane" size="12 12 0.1" material="grid"/>

    <geom name="arena_north" class="visual" type="box" pos="0 10 0.002" size="10.05 0.05 0.002" material="arena"/>
    <geom name="arena_south" class="visual" type="box" pos="0 -10 0.002" size="10.05 0.05 0.002" material="arena"/>
    <geom name="arena_east" class="visual" type="box" pos="10 0 0.002" size="0.05 10.05 0.002" material="arena"/>
    <geom name="arena_west" class="visual" type="box" pos="-10 0 0.002" size="0.05 10.05 0.002" material="arena"/>

    <body name="robot" pos="0 0 0.033">
      <freejoint name="root"/>
      <geom name="chassis" type="box" size="0.069 0.062 0.085" pos="-0.032 0 0.062" mass="0.79" material="chassis"/>
      <geom name="deck" class="visual" type="cylinder" size="0.07 0.004" pos="-0.032 0 0.15" material="deck"/>
      <geom name="front_marker" class="visual" type="box" size="0.01 0.02 0.005" pos="0.03 0 0.15" material="front_marker"/>
      <!-- Seen from the top camera 26 m up the robot is a few pixels wide; this
           visual-only disc (no mass, no contacts) and arrow make it visible. -->
      <geom name="top_marker" class="visual" type="cylinder" size="0.18 0.002" pos="-0.032 0 0.16" material="front_marker"/>
      <geom name="top_arrow" class="visual" type="box" size="0.12 0.03 0.003" pos="0.12 0 0.162" material="chassis"/>
      <!-- Frictionless ball caster: condim 1 gives a normal force only; priority makes
           MuJoCo use this geom's condim rather than the floor's (the maximum). -->
      <geom name="caster" type="sphere" size="0.01" pos="-0.081 0 -0.023" mass="0.01" condim="1" priority="1" material="caster"/>
      <body name="left_wheel" pos="0 0.08 0">
        <joint name="left_wheel" class="wheel"/>
        <geom name="left_wheel" class="wheel"/>
        <geom name="left_tyre" class="visual" type="cylinder" size="0.033 0.009" euler="1.5707963 0 0" material="wheel"/>
      </body>
      <body name="right_wheel" pos="0 -0.08 0">
        <joint name="right_wheel" class="wheel"/>
        <geom name="right_wheel" class="wheel"/>
        <geom name="right_tyre" class="visual" type="cylinder" size="0.033 0.009" euler="1.5707963 0 0" material="wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!--
      Velocity servos on the wheel joints. forcerange is a torque limit below the
      Dynamixel XL430's stall torque (1.4 N m) and low enough that a full-speed
      reversal of both wheels cannot lift the caster or flip the robot.
    -->
    <velocity name="left_motor" joint="left_wheel" kv="0.5" ctrlrange="-20 20" forcerange="-0.3 0.3"/>
    <velocity name="right_motor" joint="right_wheel" kv="0.5" ctrlrange="-20 20" forcerange="-0.3 0.3"/>
  </actuator>
</mujoco>
