"""Onboard software: ball measurement from images, velocity estimation, visual servo law."""
