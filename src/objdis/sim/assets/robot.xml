<!--
  The objdis mobile manipulator (a ManipulaTHOR-like agent), robot only. Included by every kitchen scene.

  Frames: the base moves on the floor through three joints (base_x, base_y, base_yaw); its forward axis is +x.
  The head camera sits at 1.5 m, 0.16 m ahead of the base centre, and pitches down by the task's
  horizon (head_tilt, + = down). The arm root (0.12 m ahead of the base centre, on the front of the
  mast) slides on a vertical lift (0.451 .. 1.801 m above the floor, ManipulaTHOR's range), then a
  shoulder yaw, shoulder pitch, elbow pitch and wrist pitch chain ends in a magnetic gripper sphere.
  Every joint is driven kinematically by objdis.sim.robot (positions are set, never actuated), so the
  robot pushes loose objects but is never pushed by them.

  Collision geoms (class robot_collision) use contype 4 / conaffinity 3 (see mjcf_common.py) and a 3 cm
  margin with an equal gap: contacts closer than 3 cm are reported (to detect objects near a motion)
  but only act once geoms really touch.
-->
<mujoco model="objdis_robot">
  <default>
    <default class="robot">
      <joint damping="0" armature="1"/>
      <default class="robot_collision">
        <geom contype="4" conaffinity="3" group="3" margin="0.03" gap="0.03" friction="0.8 0.005 0.0001"
              solref="0.005 1" rgba="0.9 0.4 0.4 0.3"/>
      </default>
      <default class="robot_body_visual">
        <geom contype="0" conaffinity="0" group="1" density="0" material="robot_body"/>
      </default>
      <default class="robot_arm_visual">
        <geom contype="0" conaffinity="0" group="2" density="0" material="robot_arm"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="robot_body" rgba="0.18 0.18 0.2 1" specular="0.2"/>
    <material name="robot_arm" rgba="0.72 0.72 0.76 1" specular="0.3"/>
    <material name="robot_joint" rgba="0.15 0.15 0.17 1"/>
    <material name="robot_gripper" rgba="0.95 0.55 0.1 1"/>
  </asset>

  <worldbody>
    <body name="robot_base" childclass="robot" sleep="never">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0.3" mass="40" diaginertia="2 2 1"/>
      <!-- collision: base drum and mast -->
      <geom name="base_collision" class="robot_collision" type="cylinder" size="0.22 0.15" pos="0 0 0.18"/>
      <geom name="mast_collision" class="robot_collision" type="box" size="0.04 0.05 0.78" pos="0.0 0 1.1"/>
      <!-- visuals: drum, bumper, wheels, mast, head -->
      <geom name="base_visual" class="robot_body_visual" type="cylinder" size="0.22 0.14" pos="0 0 0.18"/>
      <geom name="bumper_visual" class="robot_body_visual" type="cylinder" size="0.225 0.02" pos="0 0 0.06"
            material="robot_joint"/>
      <geom name="wheel_left_visual" class="robot_body_visual" type="cylinder" size="0.05 0.015"
            pos="0 0.17 0.05" euler="1.5708 0 0" material="robot_joint"/>
      <geom name="wheel_right_visual" class="robot_body_visual" type="cylinder" size="0.05 0.015"
            pos="0 -0.17 0.05" euler="1.5708 0 0" material="robot_joint"/>
      <geom name="mast_visual" class="robot_body_visual" type="box" size="0.035 0.045 0.78" pos="0.0 0 1.1"/>
      <body name="head" pos="0.10 0 1.5">
        <joint name="head_tilt" type="hinge" axis="0 1 0" range="-1.0 1.2"/>
        <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
        <geom name="head_visual" class="robot_body_visual" type="box" size="0.05 0.09 0.04"/>
        <!-- MuJoCo cameras look along their -z with +y up: image right = robot right (-y), image up = +z. -->
        <camera name="head_camera" pos="0.06 0 0" xyaxes="0 -1 0 0 0 1" fovy="100"/>
        <site name="head_camera_site" pos="0.06 0 0" size="0.01" group="3"/>
      </body>
      <body name="arm_lift" pos="0.08 0 0">
        <joint name="lift" type="slide" axis="0 0 1" range="0.451 1.801"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
        <geom name="carriage_visual" class="robot_arm_visual" type="box" size="0.03 0.06 0.04" pos="0 0 0"
              material="robot_joint"/>
        <body name="arm_root" pos="0.04 0 0">
          <site name="arm_root_site" size="0.01" group="3"/>
          <joint name="shoulder_yaw" type="hinge" axis="0 0 1" range="-2.6 2.6"/>
          <inertial pos="0 0 0" mass="0.5" diaginertia="0.001 0.001 0.001"/>
          <geom name="shoulder_visual" class="robot_arm_visual" type="cylinder" size="0.035 0.03"
                material="robot_joint"/>
          <body name="upper_arm">
            <joint name="shoulder_pitch" type="hinge" axis="0 1 0" range="-2.2 1.75"/>
            <inertial pos="0.165 0 0" mass="0.6" diaginertia="0.001 0.006 0.006"/>
            <geom name="upper_arm_collision" class="robot_collision" type="capsule" size="0.025"
                  fromto="0.03 0 0 0.30 0 0"/>
            <geom name="upper_arm_visual" class="robot_arm_visual" type="capsule" size="0.022"
                  fromto="0 0 0 0.33 0 0"/>
            <body name="forearm" pos="0.33 0 0">
              <joint name="elbow" type="hinge" axis="0 1 0" range="-0.05 3.0"/>
              <inertial pos="0.15 0 0" mass="0.4" diaginertia="0.001 0.004 0.004"/>
              <geom name="elbow_visual" class="robot_arm_visual" type="sphere" size="0.03" material="robot_joint"/>
              <geom name="forearm_collision" class="robot_collision" type="capsule" size="0.02"
                    fromto="0.03 0 0 0.27 0 0"/>
              <geom name="forearm_visual" class="robot_arm_visual" type="capsule" size="0.018"
                    fromto="0 0 0 0.31 0 0"/>
              <body name="hand" pos="0.33 0 0">
                <joint name="wrist_pitch" type="hinge" axis="0 1 0" range="-3.1 3.1"/>
                <inertial pos="0 0 0" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>
                <geom name="gripper_collision" class="robot_collision" type="sphere" size="0.035"/>
                <geom name="gripper_visual" class="robot_arm_visual" type="sphere" size="0.035"
                      material="robot_gripper"/>
                <!-- The magnet: an object touching this sphere is picked up (never collides). -->
                <geom name="magnet" type="sphere" size="0.06" contype="0" conaffinity="0" group="3"
                      density="0" rgba="1 0.6 0 0.2"/>
                <site name="hand_site" size="0.01" group="3"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
