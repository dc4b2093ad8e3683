"""RRT* with footprint checks, edge and frontier nodes, and sub-goal selection."""
