name: talos_iva_collision
description: >
  Paper IV-A on PAL's Talos (robots/talos.yaml, its IMU on the torso): collision avoidance
  between each wrist (arm_*_7_link) and the torso (torso_2_link), delta_min = 5 cm, safety
  margin h_d = 3 cm. At 0.5 s the posture task is given shoulder and elbow targets that swing
  both forearms inwards, into the torso (unconstrained, the wrists would sink 6.7 cm into it);
  the constraints stop them at delta_min.
duration: 6.0
robot: robots/talos.yaml
formulation: adaptive_gains
formulations:
  adaptive_gains: {type: adaptive_gains, h_d: 0.03, xi: 1.2, phi_p: 16.7, phi_v: 16.7}
  velocity_damper: {type: velocity_damper, h_d: 0.03, alpha: 5.0}
  viability: {type: viability, h_d: 0.03}
controller:
  tasks:
    posture:
      type: posture
      kp: 10.0
    com:
      type: com
      kp: 10.0
      weight: 100.0
  constraints:
    wrists:
      type: distance
      pairs: [[torso_2_link, arm_right_7_link], [torso_2_link, arm_left_7_link]]
      delta_min: [0.05, 0.05]
      formulation: selected
timeline:
  - t: 0.5
    posture: {arm_left_1_joint: -0.5, arm_left_2_joint: 0.05, arm_left_3_joint: -1.2,
              arm_left_4_joint: -1.6, arm_right_1_joint: 0.5, arm_right_2_joint: -0.05,
              arm_right_3_joint: 1.2, arm_right_4_joint: -1.6}
analysis:
  constraints: [wrists]
  noise_floor: 1.0e-3
