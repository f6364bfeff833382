name: iva_variable_bound
description: >
  Paper IV-A, Fig. 6: the torso-elbow distances with a time-varying delta_min. The arms start
  closer to the torso (shoulder roll +-0.1 rad, delta about 8 cm) than the initial delta_min
  of 10 cm, so the constraint is violated at t = 0 (h < 0). The posture task drives the elbows
  towards delta_target (about 4.6 cm); delta_min then moves 10 -> 6 -> 8 -> 3 cm. Expected:
  no QP failure, delta converges to delta_min wherever delta_min >= delta_target, and to
  delta_target where delta_min is below it.
duration: 14.0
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
    positions: [-0.38, 0.72, -0.34, -0.38, 0.72, -0.34, -0.1, -0.05, -0.52, 0.1, -0.05, -0.52]
controller:
  tasks:
    posture: {type: posture, kp: 10.0}
    com: {type: com, kp: 10.0, weight: 100.0}
  constraints:
    elbows:
      type: distance
      pairs: [[WAIST_R_S, R_ELBOW_P_S], [WAIST_R_S, L_ELBOW_P_S]]
      delta_min: [0.10, 0.10]
      formulation: selected
timeline:
  - t: 0.5
    posture: {R_SHOULDER_R: 0.17, R_SHOULDER_Y: 0.8, L_SHOULDER_R: -0.17, L_SHOULDER_Y: -0.8}
  - {t: 3.0, bound: elbows, value: 0.06, rate: 0.01}
  - {t: 8.0, bound: elbows, value: 0.08, rate: 0.01}
  - {t: 11.0, bound: elbows, value: 0.03, rate: 0.02}
analysis:
  constraints: [elbows]
  noise_floor: 1.0e-3
