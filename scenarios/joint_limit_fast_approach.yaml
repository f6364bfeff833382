name: joint_limit_fast_approach
description: >
  Issue 11 item 2: a fast joint-limit approach. Under a stiff posture task (kp 40) both elbows
  are driven from -0.52 rad to 0.4 rad, past their upper limit 0 (about 2 rad/s at the
  activation margin h_d = 0.1 rad), and both wrists' roll from 0 to +-2.3 rad, past +-1.92.
  With the paper's gains the row activates at h_d and asks for hd0^2 / h_d (about 40 rad/s^2)
  at once; with a deceleration budget (adaptive_gains_budget, a_max) it activates earlier and
  asks for a_max (without a_max: the paper's rule).
duration: 4.0
formulation: adaptive_gains
formulations:
  adaptive_gains: {type: adaptive_gains, h_d: 0.1, xi: 1.2, phi_p: 5.0, phi_v: 5.0, a_max: 15.0}
  velocity_damper: {type: velocity_damper, h_d: 0.1, alpha: 5.0}
  viability: {type: viability, h_d: 0.1}
controller:
  tasks:
    posture: {type: posture, kp: 40.0}
    com: {type: com, kp: 10.0, weight: 100.0}
  constraints:
    arm_limits:
      type: joint_position
      joints: [R_ELBOW_P, L_ELBOW_P, R_WRIST_R, L_WRIST_R]
      formulation: selected
timeline:
  - t: 0.5
    posture: {R_ELBOW_P: 0.4, L_ELBOW_P: 0.4, R_WRIST_R: 2.3, L_WRIST_R: -2.3}
analysis:
  constraints: [arm_limits]
  noise_floor: 1.0e-3
