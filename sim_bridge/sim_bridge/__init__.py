"""MuJoCo simulator of the robot as a ROS 2 node."""
