"""The lab: runs, recordings, metrics, studies and the report; the only code that composes the
simulator, the control law and the ROS graph."""
