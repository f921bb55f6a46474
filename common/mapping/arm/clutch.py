"""Clutch: the arm mapper's engagement state (uncalibrated → disengaged ⇄ engaged).

Disengaged, the robot holds its last target and the operator moves freely; engaging again
re-indexes eq 7's references (``MotionMap.reindex``) to the current human and robot poses,
so the target does not jump. Calibration always leaves the clutch disengaged: a new
calibration changes the human pose the references were taken in.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["Clutch", "ClutchError", "ClutchState"]


class ClutchState(StrEnum):
    UNCALIBRATED = "uncalibrated"
    DISENGAGED = "disengaged"
    ENGAGED = "engaged"


class ClutchError(RuntimeError):
    """A clutch action that the current state does not allow."""


class Clutch:
    """Engagement state with counters (engagements, calibrations)."""

    def __init__(self) -> None:
        self.state = ClutchState.UNCALIBRATED
        self.engagements = 0
        self.calibrations = 0

    @property
    def engaged(self) -> bool:
        return self.state is ClutchState.ENGAGED

    def calibrated(self) -> None:
        """A calibration finished: disengage (re-engaging will re-index)."""
        self.calibrations += 1
        self.state = ClutchState.DISENGAGED

    def engage(self) -> bool:
        """Engage; True if this is a new engagement (the caller re-indexes), False if it
        was already engaged (idempotent: a repeated request must not re-index mid-motion).

        Raises:
            ClutchError: before the first calibration.
        """
        if self.state is ClutchState.UNCALIBRATED:
            raise ClutchError("cannot engage before IMU calibration: call control/calibrate "
                              "with the arm hanging down, palm toward the body")
        if self.state is ClutchState.ENGAGED:
            return False
        self.state = ClutchState.ENGAGED
        self.engagements += 1
        return True

    def disengage(self) -> None:
        """Release: the robot holds; no effect when not engaged."""
        if self.state is ClutchState.ENGAGED:
            self.state = ClutchState.DISENGAGED
