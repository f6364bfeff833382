name: ivc_relative_velocity
description: >
  Paper IV-C, Fig. 11: the relative velocity of the torso-elbow pairs (the rate of their
  distance) is bounded below, -delta_dot <= v_max, with a variable bound, while the posture task
  swings the arms in towards the torso. A velocity-type constraint is enforced by the ODI
  hdd + gamma hd >= 0 (eq. 23): adaptive_gains uses gamma = 10 as in the paper;
  velocity_damper and viability use gamma = 1/dt = 200, the value the paper reports making
  the QP fail near the 0.05 m/s bound.
duration: 8.0
formulation: adaptive_gains
formulations:
  adaptive_gains: {type: adaptive_gains, h_d: 0.04, gamma: 10.0}
  velocity_damper: {type: velocity_damper, h_d: 0.04}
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
    elbow_speed:
      type: relative_velocity
      pairs: [[WAIST_R_S, R_ELBOW_P_S], [WAIST_R_S, L_ELBOW_P_S]]
      min_rate: [-0.05, -0.05]
      formulation: selected
timeline:
  - t: 0.5
    posture: {R_SHOULDER_R: 0.0, L_SHOULDER_R: 0.0}
  - {t: 2.0, bound: elbow_speed, value: -0.02, rate: 0.05}
  - {t: 4.0, bound: elbow_speed, value: -0.08, rate: 0.1}
  - {t: 5.5, bound: elbow_speed, value: -0.03, rate: 0.1}
analysis:
  constraints: [elbow_speed]
  noise_floor: 1.0e-3
