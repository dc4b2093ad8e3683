"""Terrains, the PyBullet Husky world, the LiDAR model and localisation."""
