"""The bags: rosbag2-compatible MCAP writing, reading, info and recovery; tick coverage."""
