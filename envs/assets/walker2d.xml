<!--
  nspg Walker2d: a planar biped (torso, two thigh/leg/foot chains) on a 3-dof root, in local
  coordinates. Numerically identical to Gymnasium's walker2d_v5.xml (both feet friction 1.9).
  The D4RL v2 variant (gym's walker2d.xml: right foot 0.9) is made by the env at load time by
  setting the first friction coefficient of geom "foot_geom", see `Walker2dConfig`.
-->
<mujoco model="walker2d">
  <compiler angle="degree" inertiafromgeom="true"/>
  <option timestep="0.002" integrator="RK4"/>

  <default>
    <joint limited="true" armature="0.01" damping=".1"/>
    <geom contype="1" conaffinity="0" condim="3" density="1000" friction=".7 .1 .1" rgba="0.8 0.6 .4 1"/>
  </default>

  <worldbody>
    <light directional="true" pos="0 0 1.3" dir="-0 0 -1.3" diffuse="1 1 1" specular=".1 .1 .1" cutoff="100" exponent="1"/>
    <geom name="floor" type="plane" pos="0 0 0" size="40 40 40" conaffinity="1" condim="3" material="MatPlane" rgba="0.8 0.9 0.8 1"/>
    <body name="torso" pos="0 0 1.25">
      <camera name="track" mode="trackcom" pos="0 -3 -0.25" xyaxes="1 0 0 0 0 1"/>
      <joint name="rootx" type="slide" pos="0 0 -1.25" axis="1 0 0" limited="false" armature="0" damping="0" stiffness="0"/>
      <joint name="rootz" type="slide" pos="0 0 -1.25" axis="0 0 1" ref="1.25" limited="false" armature="0" damping="0" stiffness="0"/>
      <joint name="rooty" type="hinge" pos="0 0 0" axis="0 1 0" limited="false" armature="0" damping="0" stiffness="0"/>
      <geom name="torso_geom" type="capsule" size="0.050000000000000003 0.19999999999999996" friction="0.9"/>

      <!-- right leg -->
      <body name="thigh" pos="0 0 -0.19999999999999996">
        <joint name="thigh_joint" type="hinge" pos="0 0 0" axis="0 -1 0" range="-150 0"/>
        <geom name="thigh_geom" type="capsule" pos="0 0 -0.22500000000000009" size="0.050000000000000003 0.22500000000000003" friction="0.9"/>
        <body name="leg" pos="0 0 -0.70000000000000007">
          <joint name="leg_joint" type="hinge" pos="0 0 0.25" axis="0 -1 0" range="-150 0"/>
          <geom name="leg_geom" type="capsule" size="0.040000000000000001 0.25" friction="0.9"/>
          <body name="foot" pos="0.20000000000000001 0 -0.34999999999999998">
            <joint name="foot_joint" type="hinge" pos="-0.20000000000000001 0 0.10000000000000001" axis="0 -1 0" range="-45 45"/>
            <geom name="foot_geom" type="capsule" pos="-0.10000000000000001 0 0.10000000000000001" quat="0.70710678118654757 0 -0.70710678118654746 0" size="0.059999999999999998 0.10000000000000001" friction="1.9"/>
          </body>
        </body>
      </body>

      <!-- left leg -->
      <body name="thigh_left" pos="0 0 -0.19999999999999996">
        <joint name="thigh_left_joint" type="hinge" pos="0 0 0" axis="0 -1 0" range="-150 0"/>
        <geom name="thigh_left_geom" type="capsule" pos="0 0 -0.22500000000000009" size="0.050000000000000003 0.22500000000000003" friction="0.9" rgba=".7 .3 .6 1"/>
        <body name="leg_left" pos="0 0 -0.70000000000000007">
          <joint name="leg_left_joint" type="hinge" pos="0 0 0.25" axis="0 -1 0" range="-150 0"/>
          <geom name="leg_left_geom" type="capsule" size="0.040000000000000001 0.25" friction="0.9" rgba=".7 .3 .6 1"/>
          <body name="foot_left" pos="0.20000000000000001 0 -0.34999999999999998">
            <joint name="foot_left_joint" type="hinge" pos="-0.20000000000000001 0 0.10000000000000001" axis="0 -1 0" range="-45 45"/>
            <geom name="foot_left_geom" type="capsule" pos="-0.10000000000000001 0 0.10000000000000001" quat="0.70710678118654757 0 -0.70710678118654746 0" size="0.059999999999999998 0.10000000000000001" friction="1.9" rgba=".7 .3 .6 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor joint="thigh_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="leg_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="foot_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="thigh_left_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="leg_left_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
    <motor joint="foot_left_joint" ctrllimited="true" ctrlrange="-1.0 1.0" gear="100"/>
  </actuator>

  <asset>
    <texture type="skybox" builtin="gradient" width="100" height="100" rgb1=".4 .5 .6" rgb2="0 0 0"/>
    <texture name="texgeom" type="cube" builtin="flat" width="127" height="1278" mark="cross" markrgb="1 1 1" random="0.01" rgb1="0.8 0.6 0.4" rgb2="0.8 0.6 0.4"/>
    <texture name="texplane" type="2d" builtin="checker" width="100" height="100" rgb1="0 0 0" rgb2="0.8 0.8 0.8"/>
    <material name="MatPlane" texture="texplane" texrepeat="60 60" reflectance="0.5" shininess="1" specular="1"/>
    <material name="geom" texture="texgeom" texuniform="true"/>
  </asset>
</mujoco>
