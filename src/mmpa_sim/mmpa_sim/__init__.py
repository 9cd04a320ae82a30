"""The MMPA simulator node over mmpa_model: trials as a ROS 2 service, Bode and budget tools."""
