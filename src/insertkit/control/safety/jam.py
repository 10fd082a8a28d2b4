"""Jam and wedge detection in the bore, and a bounded recovery (the descent's hook).

Why: a tight fit met tilted stalls in two-point contact (Whitney, J. Dyn. Sys. Meas. Control
104:65-77, 1982): jammed (the applied force and moment are in the wrong proportion: the contacts
hold them) or wedged (the contact forces hold each other: the peg stays even with no load). A
descent that only pushes would end at the force limit or read a "steady" wrench in the bore as if
the peg rested on the plate.

What it does (base frame, SI units; the tip's height ``z``, the reference's ``z_ref``):

* **Detect** (state ``watch``), only with the tip in the bore (below the bore's top edge, the plate
  surface less the hole chamfer, by ``jam.bore_margin_m``): over the last ``jam.window_s`` the
  reference went down but the tip followed by less than ``jam.progress_fraction`` of it while the
  contact pushed back with more than ``jam.min_force_n`` or the noise's floor
  (:meth:`JamMonitor.set_noise`) (force rising, depth not), or at once when ``F_z`` reaches
  ``jam.force_fraction`` of the hard force limit.
* **Recover**, at most ``jam.max_recoveries`` times, each a phase of its own in the trace
  (``PHASE_RECOVER``): *realign* by the measured moment, turning the commanded orientation by
  ``gain * M_tip / K_theta`` (``M_tip`` the contact moment about the tip, ``K_theta`` the wrist's
  rotational stiffness, plus the tilt of two-point contact at the stall's depth: the turn that lets
  the peg hang upright, :meth:`JamMonitor.upright_turn`; measured at the stall, made out of the
  bore over a short ramp (``realign``); a rigid wrist skips it). The moment is the mean over the
  stall's window less the mean over the approach's free-space readings (the tip above the plate):
  a single reading carries the force noise times the sensor's lever, and the tare's own force
  error times that lever is a bias of the same size as the signal; the two-point tilt, which takes
  only the moment's direction, is turned only where that moment is ``DIRECTION_SNR`` times its
  noise. *Back off* first (``backoff``: the reference rises at the approach speed to
  ``jam.backoff_m`` above the bore's top edge, out of the bore); the horizontal reference moves
  once to where the bore held the tip at the stall and the horizontal command holds there for the
  whole recovery (no lateral accommodation: out of the bore the reading carries the turned tool's
  weight). Then *re-descend* (``redescend``) with a small compliant
  wiggle of the orientation (``jam.wiggle_deg``, ``jam.wiggle_hz``, two axes in quadrature, for
  ``jam.wiggle_s``) until the tip is below where it stalled.
* **Wedged or jammed**: a back-off in which the contact pulls the peg down by more than
  ``jam.wedge_pull_n`` while the tip does not rise is a wedge (the bore holds the peg against the
  arm); when the recoveries are spent the descent ends with :attr:`Reason.WEDGED` if the last
  back-off saw one, else :attr:`Reason.JAMMED`.

The monitor only shapes the reference and the orientation command; the descent's own safety
supervisor still checks every tick, so no recovery can push past the force limit. Controllers
never see the simulator: the monitor reads the :class:`~insertkit.robot.RobotState` only.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats
from scipy.spatial.transform import Rotation

from insertkit.config import Config
from insertkit.reasons import Reason
from insertkit.robot import RobotState

__all__ = ["JamAction", "JamMonitor", "make_jam_monitor"]


@dataclass(frozen=True, slots=True)
class JamAction:
    """What the descent does this tick.

    Attributes:
        z_ref: the reference height to use (m, base frame), or None: the descent's own.
        orientation: (4,) quaternion (w, x, y, z) to command, or None: keep the current one.
        recovering: this tick belongs to a recovery (the trace's ``PHASE_RECOVER``).
        stop: end the descent with this reason (``wedged`` or ``jammed``), or None.
        xy_shift: (2,) a shift to make once, and keep, in the descent's horizontal reference (m, base
            frame), or None.
    """

    z_ref: float | None = None
    orientation: NDArray[np.float64] | None = None
    recovering: bool = False
    stop: Reason | None = None
    xy_shift: NDArray[np.float64] | None = None


_CONTINUE = JamAction()

#: the realignment turns by the two-point tilt only where the stall's moment is this many times its
#: noise (1 sigma per component): its direction is then known to about 1 / 3 rad (20 deg), and the
#: turn leaves at most ~1/3 of the tilt; a moment in the noise points anywhere, and a full turn in a
#: wrong direction tilts the peg up to twice as far
DIRECTION_SNR = 3.0


class JamMonitor:
    """The detector and its bounded recovery (see the module docstring).

    Args:
        config: ``jam``, ``geometry`` (the bore's top edge), ``descent`` and ``safety`` (the force
            limit), ``accommodation`` (the approach speed), ``robot`` (the wrist's stiffness).
        period_s: the control period (s).
        surface_z_m: the plate surface's height (m, base frame).
    """

    def __init__(self, config: Config, *, period_s: float, surface_z_m: float) -> None:
        j = config.jam
        self.cfg = j
        self.period = period_s
        g = config.geometry
        self.z_top = surface_z_m - g.hole_chamfer_m  # the bore's top edge
        self.z_bore = self.z_top - j.bore_margin_m
        # a round part's diametral clearance D - d, for the tilt of two-point contact (None: not round)
        self.gap = (2.0 * (g.hole_radius_m - g.peg_radius_m)) if g.shape == "round" else None
        self.max_tilt = math.acos(g.peg_radius_m / g.hole_radius_m) if g.shape == "round" else 0.0
        self.window = max(2, round(j.window_s / period_s))
        self.force_at_once = j.force_fraction * config.safety.force_limit_n
        self.step = config.accommodation.approach_speed_m_s * period_s
        self.k_rot = config.robot.rotational_stiffness_nm_per_rad
        self._z_noise = float(stats.norm.isf(config.safety.noise_false_alarm))
        self.min_force = j.min_force_n
        self.wedge_pull = j.wedge_pull_n
        self.state = "watch"
        #: recoveries started, and whether the last back-off found the peg wedged
        self.recoveries = 0
        self.wedge_seen = False
        self.recovery_ticks = 0
        self._hist: deque[tuple[float, float, float]] = deque(maxlen=self.window + 1)  # (z, z_ref, fz)
        # the horizontal contact moment about the tip over the same window (N*m): one reading's moment
        # carries the force noise times the sensor's lever (0.05 N x 60 mm = 3 N*mm against a stall's
        # 5-10 N*mm), so the realignment reads the window's mean
        self._mhist: deque[tuple[float, float]] = deque(maxlen=self.window + 1)
        self._sigma_m: float | None = None  # one reading's moment noise at the tip (N*m), once known
        self._sigma: NDArray[np.float64] | None = None
        # the moment's zero: the mean over the approach's free-space readings (the tip above the plate).
        # The tare averages only ``sensor.tare_samples`` readings, and the lever turns its force error
        # into ~1 N*mm per axis (0.05 N / sqrt(8) x 60 mm), as large as the signal's direction needs
        self.z_free = surface_z_m + j.bore_margin_m
        self._tare_n = config.sensor.tare_samples
        self._m_free = np.zeros(2)
        self._n_free = 0
        self._q = np.array([1.0, 0.0, 0.0, 0.0])  # the commanded orientation (w, x, y, z)
        self._q_base = self._q.copy()
        self._z_stall = 0.0
        self._z_target = 0.0
        self._z_tip0 = 0.0
        self._z_ref = 0.0
        self._t0 = 0
        self._t_hold = 0
        self._pull = False

    def set_noise(self, sigma: ArrayLike | None) -> None:
        """The sensor noise (6,) measured in free space after the tare (N, N*m per channel); None:
        unknown. The stall's force floor and the wedge's pull are single readings of F_z, so each is at
        least ``z * sigma_F`` (``z`` the one-sided normal quantile at ``safety.noise_false_alarm``):
        noise alone neither makes a stall of a tip that lags its reference nor a wedge of a back-off."""
        j = self.cfg
        if sigma is None or not np.all(np.isfinite(np.asarray(sigma, dtype=float))):
            self.min_force, self.wedge_pull = j.min_force_n, j.wedge_pull_n
            self._sigma, self._sigma_m = None, None
            return
        self._sigma = np.asarray(sigma, dtype=float).reshape(6).copy()
        self._sigma_m = None  # the lever is known at the next reading
        floor = self._z_noise * float(np.max(self._sigma[:3]))
        self.min_force, self.wedge_pull = max(j.min_force_n, floor), max(j.wedge_pull_n, floor)

    @property
    def in_bore(self) -> bool:
        """The last tip seen was in the bore (the steady detector does not apply there)."""
        return bool(self._hist) and self._hist[-1][0] < self.z_bore

    def update(self, state: RobotState, z_ref: float) -> JamAction:
        """Decide this tick from the state (wrench rotated to the base frame) and the reference
        height ``z_ref`` (m) the descent would command next."""
        z = float(state.position[2])
        w = state.wrench_at_tcp()
        fz = float(w[2])
        self._hist.append((z, z_ref, fz))
        self._mhist.append((float(w[3]), float(w[4])))
        if self._sigma is not None and self._sigma_m is None:
            self._sigma_m = self._moment_noise(state.sensor_offset)
        if z > self.z_free and self.state == "watch":
            self._n_free += 1
            self._m_free[0] += (float(w[3]) - self._m_free[0]) / self._n_free
            self._m_free[1] += (float(w[4]) - self._m_free[1]) / self._n_free
        if self.state == "watch":
            act = self._watch(z, z_ref, fz, w)
            if act.recovering and self.state == "backoff":
                # the tip held by the bore is over it; out of the bore the peg goes where it is
                # commanded, which the contact's lateral push and the accommodation moved off it (on a
                # sharp hole, beyond the clearance: the rim then lands on the edge)
                shift = np.asarray(state.position[:2], dtype=float) - np.asarray(state.commanded_position[:2], dtype=float)
                act = JamAction(z_ref=act.z_ref, orientation=act.orientation, recovering=True, xy_shift=shift)
            return act
        self.recovery_ticks += 1
        if self.state == "backoff":
            return self._backoff(z, fz)
        if self.state == "realign":
            return self._realign()
        return self._redescend(z)

    # ------------------------------------------------------------------ states
    def _watch(self, z: float, z_ref: float, fz: float, w: NDArray[np.float64]) -> JamAction:
        if z >= self.z_bore:
            return _CONTINUE
        stalled = False
        if fz >= self.force_at_once:
            stalled = True
        elif len(self._hist) > self.window and fz > self.min_force:
            z_old, ref_old, _ = self._hist[0]
            ref_adv = ref_old - z_ref
            stalled = ref_adv > 0.0 and (z_old - z) < self.cfg.progress_fraction * ref_adv
        if not stalled:
            return _CONTINUE
        if self.recoveries >= self.cfg.max_recoveries:
            return JamAction(stop=Reason.WEDGED if self.wedge_seen else Reason.JAMMED)
        self.recoveries += 1
        self.recovery_ticks += 1
        self._z_stall = z
        self._z_tip0 = z
        # out of the bore: two-point contact forms again at the same depth unless the tilt changes
        self._z_target = max(z, self.z_top) + self.cfg.backoff_m
        self._z_ref = z_ref
        self._pull = False
        self._q = self._q_base.copy()  # the orientation before this recovery: kept while backing off
        if self.k_rot is not None and self.cfg.realign_gain > 0.0:
            # the turn is measured now (the stall's moment over the window, and its depth) and made
            # once out of the bore
            m = np.mean(np.asarray(self._mhist), axis=0) - self._m_free
            n_ref = self._n_free if self._n_free else self._tare_n
            noise = None if self._sigma_m is None else self._sigma_m * math.sqrt(1.0 / len(self._mhist) + 1.0 / n_ref)
            moment = np.array([m[0], m[1], 0.0])
            turn = Rotation.from_rotvec(self.cfg.realign_gain * self.upright_turn(moment, self.z_top - z, noise))
            base = Rotation.from_quat(self._q_base, scalar_first=True)
            self._q_base = (turn * base).as_quat(scalar_first=True)
        self.state = "backoff"
        return JamAction(z_ref=self._z_ref, orientation=None, recovering=True)

    def _moment_noise(self, lever: NDArray[np.float64]) -> float:
        """One reading's noise (1 sigma, N*m) on a horizontal moment about the tip: the sensor's own
        torque noise and its force noise on the lever ``p_s - p_tcp`` (m), ``M_tip = M_s + r x F``."""
        assert self._sigma is not None
        sf, st = float(np.max(self._sigma[:3])), float(np.max(self._sigma[3:5]))
        return math.hypot(st, sf * float(np.linalg.norm(np.asarray(lever, dtype=float))))

    def upright_turn(self, moment_tip: NDArray[np.float64], depth_m: float, noise_nm: float | None = None) -> NDArray[np.float64]:
        """(3,) rotation vector (rad, base frame) that turns the command so the peg hangs upright.

        In the bore the peg's tilt is ``theta = -theta_2 M_hat`` and the wrist's spring holds
        ``M = -K_theta (theta_rest - theta)`` (``M`` the contact moment about the tip, horizontal
        part), so the turn ``-theta_rest = M / K_theta + theta_2 M_hat``: the spring's deflection plus
        the tilt of two-point contact at this depth ``l`` below the bore's top edge,
        ``theta_2 = (D - d) / l`` (Whitney's ``l theta = c D``), at most the largest tilt that fits.

        The second term takes only the moment's direction, so it is made only where the moment stands
        out of its noise: ``|M| > DIRECTION_SNR sigma_M`` (``noise_nm`` the 1-sigma noise of each
        horizontal component, N*m; None: noise unknown, always made). A moment in the noise gives no
        direction, and a full turn in a random one tilts the peg further.
        """
        m = np.array([moment_tip[0], moment_tip[1], 0.0], dtype=float)
        assert self.k_rot is not None
        turn = m / self.k_rot
        size = float(np.linalg.norm(m))
        known = noise_nm is None or size > DIRECTION_SNR * noise_nm
        if self.gap is not None and size > 0.0 and depth_m > 0.0 and known:
            turn += min(self.gap / depth_m, self.max_tilt, math.radians(self.cfg.max_tilt_deg)) * m / size
        return turn

    def _backoff(self, z: float, fz: float) -> JamAction:
        if fz < -self.wedge_pull and z < self._z_tip0 + 0.2 * self.cfg.backoff_m:
            self._pull = True  # the bore holds the peg against the arm's pull
        self._z_ref = min(self._z_ref + self.step, self._z_target)
        if self._z_ref >= self._z_target and self._hold_ticks():
            rose = z > self._z_tip0 + 0.5 * self.cfg.backoff_m
            self.wedge_seen = self._pull and not rose
            self.state = "realign"
            self._t0 = self.recovery_ticks
        return JamAction(z_ref=self._z_ref, orientation=None, recovering=True)

    def _realign(self) -> JamAction:
        """Out of the bore: turn the command to the realigned orientation over ``jam.wiggle_s / 2``
        (a step would swing the peg on the wrist's spring)."""
        n = max(1, round(0.5 * max(self.cfg.wiggle_s, 0.1) / self.period))
        f = min(1.0, (self.recovery_ticks - self._t0) / n)
        q = None
        if self.k_rot is not None:
            a, b = Rotation.from_quat(self._q, scalar_first=True), Rotation.from_quat(self._q_base, scalar_first=True)
            q = (Rotation.from_rotvec(f * (b * a.inv()).as_rotvec()) * a).as_quat(scalar_first=True)
        if f >= 1.0:
            self.state = "redescend"
            self._t0 = self.recovery_ticks
        return JamAction(z_ref=self._z_ref, orientation=q, recovering=True)

    def _hold_ticks(self) -> bool:
        """The reference waits at the back-off's top for half the window (the tip follows)."""
        self._t_hold += 1
        if self._t_hold >= max(1, self.window // 2):
            self._t_hold = 0
            return True
        return False

    def _redescend(self, z: float) -> JamAction:
        self._z_ref -= self.step
        q = None
        if self.k_rot is not None:
            t = (self.recovery_ticks - self._t0) * self.period
            q = self._q_base
            if t < self.cfg.wiggle_s and self.cfg.wiggle_deg > 0.0:
                a = math.radians(self.cfg.wiggle_deg)
                ph = 2.0 * math.pi * self.cfg.wiggle_hz * t
                wig = Rotation.from_rotvec([a * math.sin(ph), a * math.cos(ph) - a, 0.0])
                q = (wig * Rotation.from_quat(self._q_base, scalar_first=True)).as_quat(scalar_first=True)
        if z < self._z_stall - 0.2 * self.cfg.backoff_m:
            self.state = "watch"
            self._hist.clear()
            self._mhist.clear()
            return JamAction(z_ref=self._z_ref, orientation=q if q is None else self._q_base, recovering=True)
        if self._z_ref < self._z_stall - self.cfg.backoff_m:
            # the reference is well below the stall and the tip did not follow: stalled again
            self.state = "watch"
            self._hist.clear()
            self._mhist.clear()
        return JamAction(z_ref=self._z_ref, orientation=q, recovering=True)


def make_jam_monitor(config: Config, *, period_s: float, surface_z_m: float) -> JamMonitor | None:
    """The descent's jam monitor, or None where ``jam.enabled`` is false."""
    if not config.jam.enabled:
        return None
    return JamMonitor(config, period_s=period_s, surface_z_m=surface_z_m)
