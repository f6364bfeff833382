# Change the bound of a constraint at run time.
# The new bound is reached at `rate` [unit/s] (a ramp) when rate > 0, or at once when
# rate == 0. Units follow the constraint's geometry: [m] for distances, [rad] for joints,
# [m/s] or [rad/s] for velocity-type constraints.

# header.stamp: when to apply the change (the controller's clock: the joint states' stamps, sim
# time under simulation). A stamp ahead of the controller's last state is applied by the first
# control cycle stamped at or after it; 0 (or a past stamp) applies at the next cycle.
std_msgs/Header header

# Name of the constraint as given in the controller's parameters.
string constraint_name

# Index of the row inside the constraint, or -1 for every row.
int32 row -1

# New bound [unit of the geometry].
float64 bound

# Ramp rate towards the new bound [unit/s]; 0 means a step.
float64 rate 0.0
