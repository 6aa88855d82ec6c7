"""Ingest: decode recorded passes (MCAP, ROS 1 bags, ROS 2 bags) into time-indexed columnar streams."""
