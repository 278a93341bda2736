"""The byte-level readers behind bags: ROS 1 chunks, MCAP records, sqlite pages, ranges."""
