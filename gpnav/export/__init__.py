"""Export of gpnav's maps, plans and trials to the tools ROS users already have (ROS2 MCAP bags
that RViz, Foxglove and Lichtblick open)."""
