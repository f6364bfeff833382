name: ivb_com_joint_limits
description: >
  Paper IV-B, Fig. 8 and 10: the CoM is kept inside a conservative support polygon (world xy,
  a 7 x 12 cm rectangle around the CoM, well inside the feet) while the right hand reaches an
  unreachable target far ahead; then the left shoulder is driven beyond its roll and pitch
  limits. All constraints together, ankle compliance on (the unmodelled flexibility the paper
  blames for its 2 mm CoM overshoots). The floating base is estimated by the kinematic-inertial
  observer from the IMU.
duration: 10.0
formulation: adaptive_gains
formulations:
  # h_d 5 cm, phi = 0.5/h_d and rate_min 2 1/s: the CoM decelerates over a longer distance and
  # with lower gains. With h_d 2 cm (phi 25, rate_min 5) the deceleration demanded at the bound
  # excites the (lightly damped) ankle-flex mode: ~9 mm true overshoots and a sustained 1.2 Hz
  # CoM oscillation at the bound (std 7.8 mm).
  adaptive_gains: {type: adaptive_gains, h_d: 0.05, xi: 1.2, phi_p: 10.0, phi_v: 10.0, rate_min: 2.0}
  velocity_damper: {type: velocity_damper, h_d: 0.05, alpha: 5.0}
  viability: {type: viability, h_d: 0.05}
sim:
  ankle_compliance: {enabled: true}
controller:
  # The base angular velocity from the gyro (linear from the anchored feet): consistent with the
  # IMU tilt the base orientation comes from. With the default (contact_jacobian: angular from
  # the leg joints) the ankle-flex rotation is in the CoM position but not in its velocity, the
  # CoM rows cannot damp it and the robot tips forward (CoM 98 mm out at 4.1 s), then the QP
  # fails every cycle.
  estimator: {base_velocity: gyro}
  tasks:
    posture: {type: posture, kp: 10.0}
    right_hand: {type: frame_position, frame: r_wrist, kp: 30.0, weight: 100.0}
  constraints:
    com_polygon:
      type: com_polygon
      vertices: [[0.0, -0.06], [0.07, -0.06], [0.07, 0.06], [0.0, 0.06]]
      formulation: selected
    left_shoulder:
      type: joint_position
      joints: [L_SHOULDER_R, L_SHOULDER_P]
      formulation: {type: adaptive_gains, h_d: 0.1, xi: 1.2, phi_p: 5.0, phi_v: 5.0}
timeline:
  - {t: 0.5, target: right_hand, point: [0.75, -0.3, 1.0]}
  - t: 4.0
    posture: {L_SHOULDER_R: 2.0, L_SHOULDER_P: -3.4}
analysis:
  constraints: [com_polygon, left_shoulder]
  noise_floor: 1.0e-3
