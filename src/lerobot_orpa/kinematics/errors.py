"""Errors of the kinematics layer: each names the offending value and the fix."""


class KinematicsError(ValueError):
    """A vector of the wrong size, an unknown arm, or a target the arm cannot reach."""
