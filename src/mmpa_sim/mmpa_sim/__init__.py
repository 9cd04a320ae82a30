"""The MMPA simulator: plant, feedback controller, closed-loop trials, and the node."""
