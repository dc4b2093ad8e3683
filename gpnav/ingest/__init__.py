"""Scan ingest: ROS1/ROS2 bags, PCD and NPZ files, as one stream of `Scan`s; preprocessing."""
