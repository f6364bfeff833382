# PAL Robotics' Talos (example-robot-data 6.0.0, talos_reduced.urdf; grippers locked: 30 joints):
# everything the nodes need to know about this robot. A node-keyed params file: both nodes take it
#   sim_bridge --ros-args --params-file robots/talos.yaml
#   qp_controller --ros-args --params-file robots/talos.yaml
# and a scenario names it (robot: robots/talos.yaml). Its IMU (imu_link) is on the torso, past
# the two torso joints: the simulator reads that link, the estimator sees the base through the
# torso joints. Half-sitting posture of talos.srdf; lengths in [m], angles in [rad].
sim_bridge:
  ros__parameters:
    robot:
      urdf_path: package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf
      locked_joints: [gripper_left_joint, gripper_right_joint]
      imu_frame: imu_link
      foot_joints: [leg_left_6_joint, leg_right_6_joint]
    initial_posture:
      joints: [arm_left_1_joint, arm_left_2_joint, arm_left_4_joint, arm_left_7_joint,
               arm_right_1_joint, arm_right_2_joint, arm_right_4_joint, arm_right_7_joint,
               leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint,
               leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint,
               torso_2_joint]
      positions: [0.25847, 0.173046, -0.525366, 0.1, -0.25847, -0.173046, -0.525366, 0.1,
                  -0.411354, 0.859395, -0.448041, -0.001708, -0.411354, 0.859395, -0.448041,
                  -0.001708, 0.006761]
    servo:
      legs: {joints: ["leg_*", "torso_*"], kp: 20000.0, kv: 300.0, armature: 0.3}
      upper_body: {kp: 3000.0, kv: 60.0, armature: 0.1}
qp_controller:
  ros__parameters:
    robot:
      urdf_path: package://example-robot-data/robots/talos_data/robots/talos_reduced.urdf
      locked_joints: [gripper_left_joint, gripper_right_joint]
      imu_frame: imu_link
      reference_posture:
        joints: [arm_left_1_joint, arm_left_2_joint, arm_left_4_joint, arm_left_7_joint,
                 arm_right_1_joint, arm_right_2_joint, arm_right_4_joint, arm_right_7_joint,
                 leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint,
                 leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint,
                 torso_2_joint]
        positions: [0.25847, 0.173046, -0.525366, 0.1, -0.25847, -0.173046, -0.525366, 0.1,
                    -0.411354, 0.859395, -0.448041, -0.001708, -0.411354, 0.859395, -0.448041,
                    -0.001708, 0.006761]
    contacts:                              # the sole, 10.7 cm under the ankle roll axis
      left_foot: {frame: leg_left_6_link, sole_center: [0.0, 0.0, -0.107],
                  sole_half_size: [0.1, 0.06]}
      right_foot: {frame: leg_right_6_link, sole_center: [0.0, 0.0, -0.107],
                   sole_half_size: [0.1, 0.06]}
    tasks:
      posture:
        type: posture
        kp: 10.0
        joint_weights: {"leg_*": 30.0, "torso_*": 30.0}
