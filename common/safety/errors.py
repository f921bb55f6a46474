"""Errors of the safety layer; each message says how to fix the cause."""

from __future__ import annotations


class SafetyConfigError(ValueError):
    """A safety parameter is invalid (limits, speeds, timeouts, stream layout)."""
