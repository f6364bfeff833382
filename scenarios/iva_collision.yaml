name: iva_collision
description: >
  Paper IV-A, Fig. 5: collision avoidance between the torso (WAIST_R_S) and each elbow,
  delta_min = 6 cm, safety margin h_d = 4 cm, xi = 1.2, phi_p = phi_v = 0.5 / h_d. The robot
  starts with the shoulders stretched out (roll +-0.8 rad); at 0.5 s the posture task is given
  shoulder targets that would put the elbows 1.4 cm inside delta_min. Run it with each of the
  three formulations (run_scenario --formulation ...).
duration: 8.0
formulation: adaptive_gains
formulations:
  adaptive_gains: {type: adaptive_gains, h_d: 0.04, xi: 1.2, phi_p: 12.5, phi_v: 12.5}
  velocity_damper: {type: velocity_damper, h_d: 0.04, alpha: 5.0}
  viability: {type: viability, h_d: 0.04}
  viability_delprete: {type: viability_delprete, max_deceleration: 2.0, h_d: 0.04}
sim:
  initial_posture:
    joints: [L_HIP_P, L_KNEE, L_ANKLE_P, R_HIP_P, R_KNEE, R_ANKLE_P,
             L_SHOULDER_R, L_SHOULDER_P, L_ELBOW_P, R_SHOULDER_R, R_SHOULDER_P, R_ELBOW_P]
    positions: [-0.38, 0.72, -0.34, -0.38, 0.72, -0.34, 0.8, -0.05, -0.52, -0.8, -0.05, -0.52]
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
    elbows:
      type: distance
      pairs: [[WAIST_R_S, R_ELBOW_P_S], [WAIST_R_S, L_ELBOW_P_S]]
      delta_min: [0.06, 0.06]
      formulation: selected
timeline:
  - t: 0.5
    posture: {R_SHOULDER_R: 0.17, R_SHOULDER_Y: 0.8, L_SHOULDER_R: -0.17, L_SHOULDER_Y: -0.8}
analysis:
  constraints: [elbows]
  noise_floor: 1.0e-3
