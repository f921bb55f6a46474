"""Pace a fixed-timestep simulation to the wall clock and measure its real-time factor."""

from __future__ import annotations


class RealTimePacer:
    """Says how many physics steps are due so simulated time tracks the wall clock.

    Falling behind by more than ``max_catch_up_steps`` drops the excess (the simulation
    runs slower than real time rather than bursting); dropped steps are counted.

    Args:
        timestep_s: the physics timestep [s].
        max_catch_up_steps: most steps one call may ask for.
        now_s: monotonic clock at start [s].
        window_s: length of the window the real-time factor is measured over [s].
    """

    def __init__(self, timestep_s: float, max_catch_up_steps: int = 8, now_s: float = 0.0,
                 window_s: float = 1.0) -> None:
        if not timestep_s > 0.0:
            raise ValueError(f"timestep must be > 0 s, got {timestep_s}")
        self.timestep_s = float(timestep_s)
        self.max_catch_up_steps = int(max_catch_up_steps)
        self.window_s = float(window_s)
        self.steps = 0
        self.dropped_steps = 0
        self._t0_s = now_s
        self._owed = 0  # steps the wall clock has asked for since t0 (after drops)
        self._win_start_s = now_s
        self._win_steps = 0
        self._win_cost_s = 0.0
        self.rtf = 0.0  # simulated / wall time over the last window
        self.step_cost_ms = 0.0  # mean CPU (wall) time of one step over the last window
        self.max_rtf = 0.0  # timestep / step cost: how much faster than real time it could go

    def restart(self, now_s: float) -> None:
        """Re-anchor to ``now_s`` (after a reset or a long pause): nothing is owed."""
        self._t0_s = now_s
        self._owed = 0
        self.steps = 0

    def due(self, now_s: float) -> int:
        """Steps to run now (0 … max_catch_up_steps)."""
        target = int((now_s - self._t0_s) / self.timestep_s + 1e-6)  # 0.102/0.002 = 50.99…
        n = target - self._owed
        if n <= 0:
            return 0
        if n > self.max_catch_up_steps:
            self.dropped_steps += n - self.max_catch_up_steps
            n = self.max_catch_up_steps
        self._owed = target  # dropped time is forgiven, not owed
        return n

    def record(self, n_steps: int, cost_s: float, now_s: float) -> None:
        """``n_steps`` ran and took ``cost_s`` [s]; refresh the window figures when due."""
        self.steps += n_steps
        self._win_steps += n_steps
        self._win_cost_s += cost_s
        elapsed = now_s - self._win_start_s
        if elapsed >= self.window_s:
            self.rtf = self._win_steps * self.timestep_s / elapsed
            if self._win_steps:
                self.step_cost_ms = 1e3 * self._win_cost_s / self._win_steps
                self.max_rtf = self.timestep_s / (self._win_cost_s / self._win_steps)
            self._win_start_s = now_s
            self._win_steps = 0
            self._win_cost_s = 0.0
