"""Terrain features (slope, flatness, step height) and the traversability map."""
