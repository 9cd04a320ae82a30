"""The top floor: recording every run to rosbag2-compatible MCAP bags, replay, info."""
