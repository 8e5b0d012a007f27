"""Errors of the kinematics layer: each names the offending value and the fix."""

from lerobot_orpa.errors import OrpaError


class KinematicsError(OrpaError, ValueError):
    """A vector of the wrong size, an unknown arm, or a target the arm cannot reach."""
