"""Shared helpers of the TAIL-ILC testbed (no other package of ours is imported here)."""
