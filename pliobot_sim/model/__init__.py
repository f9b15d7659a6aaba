"""The robot and the paper's physics: numpy, and numba kernels entered through
pliobot_msgs_py.compiled; no pybullet, no ROS (the layer above the base and the recording
formats)."""
