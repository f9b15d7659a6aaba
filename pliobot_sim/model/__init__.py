"""The robot and the paper's physics: pure numpy, no pybullet, no ROS (the bottom layer)."""
