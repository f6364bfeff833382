# All constraint rows of the controller at one control cycle.
# header.stamp is the stamp of the joint state the cycle answered.
std_msgs/Header header
ConstraintState[] states
