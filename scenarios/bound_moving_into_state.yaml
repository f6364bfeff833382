name: bound_moving_into_state
description: >
  Issue 11 item 3: a bound moving into the state. As in IV-A (iva_collision.yaml) the shoulder
  targets drive the elbows onto delta_min = 6 cm, where they rest; at 4 s delta_min is raised
  3 cm at 0.1 m/s (0.3 s of ramp) and pushes the elbows outwards. Expected: no QP failure and
  the distances follow the bound within 1 mm (the ramp start is a bound event: adaptive gains
  re-latch from the state right after it).
duration: 6.0
formulation: adaptive_gains
formulations:
  adaptive_gains: {type: adaptive_gains, h_d: 0.04, xi: 1.2, phi_p: 12.5, phi_v: 12.5}
  velocity_damper: {type: velocity_damper, h_d: 0.04, alpha: 5.0}
  viability: {type: viability, h_d: 0.04}
sim:
  initial_posture:
    joints: [L_HIP_P, L_KNEE, L_ANKLE_P, R_HIP_P, R_KNEE, R_ANKLE_P,
             L_SHOULDER_R, L_SHOULDER_P, L_ELBOW_P, R_SHOULDER_R, R_SHOULDER_P, R_ELBOW_P]
    positions: [-0.38, 0.72, -0.34, -0.38, 0.72, -0.34, 0.8, -0.05, -0.52, -0.8, -0.05, -0.52]
controller:
  tasks:
    posture: {type: posture, kp: 10.0}
    com: {type: com, kp: 10.0, weight: 100.0}
  constraints:
    elbows:
      type: distance
      pairs: [[WAIST_R_S, R_ELBOW_P_S], [WAIST_R_S, L_ELBOW_P_S]]
      delta_min: [0.06, 0.06]
      formulation: selected
timeline:
  - t: 0.5
    posture: {R_SHOULDER_R: 0.17, R_SHOULDER_Y: 0.8, L_SHOULDER_R: -0.17, L_SHOULDER_Y: -0.8}
  - {t: 4.0, bound: elbows, value: 0.09, rate: 0.1}
analysis:
  constraints: [elbows]
  noise_floor: 1.0e-3
