name: g1_iva_collision
description: >
  Paper IV-A on the Unitree G1 (robots/g1.yaml): collision avoidance between each hand
  (wrist_yaw_link) and the pelvis, delta_min = 5 cm, safety margin h_d = 3 cm. At 0.5 s the
  posture task is given shoulder and elbow targets that swing both forearms inwards, into the
  pelvis (the hand meshes would overlap it); the constraints stop them at delta_min.
duration: 6.0
robot: robots/g1.yaml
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
    hands:
      type: distance
      pairs: [[pelvis_contour_link, right_wrist_yaw_link],
              [pelvis_contour_link, left_wrist_yaw_link]]
      delta_min: [0.05, 0.05]
      formulation: selected
timeline:
  - t: 0.5
    posture: {right_shoulder_pitch_joint: 0.1, right_shoulder_yaw_joint: 1.0,
              right_elbow_joint: 0.6, left_shoulder_pitch_joint: 0.1,
              left_shoulder_yaw_joint: -1.0, left_elbow_joint: 0.6}
analysis:
  constraints: [hands]
  noise_floor: 1.0e-3
