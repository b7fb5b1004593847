"""The RoboTenis robot as built, in PyBullet: the only package that imports pybullet."""
