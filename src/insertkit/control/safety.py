"""The safety supervisor: the layer below every strategy.

Every tick, before any controller integrates a reading, :meth:`SafetySupervisor.check`
inspects the :class:`~insertkit.robot.RobotState` and latches the first fault it sees:

==============  =============================================================
reason code     condition
==============  =============================================================
``nan``         a non-finite wrench, pose or time
``stale``       the sequence number has not advanced for ``stale_ticks`` ticks
``saturated``   the sensor reports saturation (Health.SATURATED)
``sensor_fault`` the sensor or arm reports a fault (SENSOR_FAULT, PROTECTIVE_STOP)
``force_limit`` ``|F| > force_limit_n`` or ``|M| > torque_limit_nm`` (contact wrench)
``drift``       free-space reading after a retract differs from zero (see ``check_drift``)
==============  =============================================================

A fault is absorbing: once latched, ``check`` keeps returning it and ``allows_motion``
stays False until :meth:`reset` is called explicitly. The caller's response to a fault
is to stop the descent and retract along the approach axis (see ``control.descent``).
"""

from __future__ import annotations

import math

import numpy as np

from insertkit.config import SafetyConfig
from insertkit.robot import Health, RobotState

__all__ = ["FAULT_REASONS", "SafetySupervisor"]

FAULT_REASONS = ("nan", "stale", "saturated", "sensor_fault", "force_limit", "drift")


class SafetySupervisor:
    """Latching fault detector over the robot's state stream."""

    def __init__(self, config: SafetyConfig | None = None) -> None:
        self.config = config or SafetyConfig()
        self.reset()

    def reset(self) -> None:
        """Clear a latched fault (an explicit operator action) and the staleness history."""
        self.fault: str | None = None
        self.fault_detail: str = ""
        self._last_seq: int | None = None
        self._same_seq = 0

    @property
    def allows_motion(self) -> bool:
        """True while no fault is latched."""
        return self.fault is None

    def _latch(self, reason: str, detail: str) -> str:
        if self.fault is None:
            self.fault, self.fault_detail = reason, detail
        return self.fault

    def check(self, state: RobotState) -> str | None:
        """Inspect one state; return the latched fault reason, or None if all is well."""
        if self.fault is not None:
            return self.fault
        w = state.wrench
        # One reduction per array: a NaN or inf anywhere makes the sum non-finite.
        if not (
            math.isfinite(state.time_s)
            and math.isfinite(w.sum())
            and math.isfinite(state.position.sum())
            and math.isfinite(state.orientation.sum())
        ):
            return self._latch("nan", "non-finite wrench or pose from the robot")
        if self._last_seq is not None and state.seq == self._last_seq:
            self._same_seq += 1
            if self._same_seq >= self.config.stale_ticks:
                return self._latch("stale", f"sequence number stuck at {state.seq} for {self._same_seq} ticks")
        else:
            self._same_seq = 0
        self._last_seq = state.seq
        if state.health & Health.SATURATED:
            return self._latch("saturated", "F/T sensor saturated")
        if state.health & (Health.SENSOR_FAULT | Health.PROTECTIVE_STOP):
            return self._latch("sensor_fault", f"robot health flags {state.health!r}")
        fx, fy, fz, mx, my, mz = w.tolist()
        f = math.sqrt(fx * fx + fy * fy + fz * fz)
        if f > self.config.force_limit_n:
            return self._latch("force_limit", f"|F| = {f:.1f} N > {self.config.force_limit_n} N")
        m = math.sqrt(mx * mx + my * my + mz * mz)
        if m > self.config.torque_limit_nm:
            return self._latch("force_limit", f"|M| = {m:.2f} N*m > {self.config.torque_limit_nm} N*m")
        return None

    def check_drift(self, free_space_wrench: np.ndarray) -> str | None:
        """After a retract: a free-space wrench (6,) far from zero means the tare drifted."""
        if self.fault is not None:
            return self.fault
        w = np.asarray(free_space_wrench, dtype=float)
        if not np.all(np.isfinite(w)):
            return self._latch("nan", "non-finite free-space wrench")
        f, m = float(np.linalg.norm(w[:3])), float(np.linalg.norm(w[3:]))
        if f > self.config.drift_tolerance_n or m > self.config.drift_tolerance_nm:
            return self._latch("drift", f"free-space reading |F| = {f:.2f} N, |M| = {m * 1e3:.1f} mN*m after retract")
        return None
