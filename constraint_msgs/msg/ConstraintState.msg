# State of one scalar constraint row at one control cycle.
#
# Convention: h >= 0 is feasible. For a position-type constraint (distance, joint position,
# CoM, box, field of view) h = sign * (value - bound); for a velocity-type constraint (joint
# velocity, relative velocity) h is the velocity margin and the row is the ODI hdd + gamma hd >= 0.
# Units follow the geometry: [m] for distances and Cartesian quantities, [rad] for joint
# positions and angles, [m/s] or [rad/s] for velocity-type rows.

# Constraint name as given in the controller's parameters, with the row suffix when the
# constraint has several rows (e.g. "elbow_r_waist", "left_shoulder_limits/L_SHOULDER_R").
string name

# Geometry kind: joint_position, joint_velocity, distance, com_polygon, cartesian_box,
# relative_velocity, field_of_view.
string geometry

# Formulation: adaptive_gains, velocity_damper, viability, first_order_velocity.
string formulation

# True when the row is in the QP this cycle (adaptive gains: h <= h_d at activation).
bool active

# Constraint value h [unit of the geometry] and its time derivative hd [unit/s], from the
# controller's estimated state.
float64 h
float64 hd

# The bound the constrained quantity is kept on the feasible side of [unit], and its rate
# [unit/s] (time-varying bounds).
float64 bound
float64 bound_rate

# Gains of the ODI hdd + Kv hd + Kp h >= 0 this cycle: Kp [1/s^2], Kv [1/s].
# For velocity-type rows Kp is 0 and Kv is gamma.
float64 kp
float64 kv

# Safety margin h_d [unit]: the row becomes active when h <= h_d.
float64 safety_margin

# By how much the row was relaxed this cycle (the QP's accelerations violate it by this much,
# [unit/s^2] for position kinds, [unit/s] for velocity kinds); 0 when it held.
float64 relaxation
