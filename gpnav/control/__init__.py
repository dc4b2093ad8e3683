"""Differential-drive waypoint control."""
