"""Setpoint trajectories: the 4th-order profile core, the trajectory class, the node."""
