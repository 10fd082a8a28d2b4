"""The in-contact slide: from where the peg rests on the plate to the next aim, under the obstacle guard.

After a reading on the plate the peg is already resting on it under the accommodation controller
(eq. 1 on z) with the known steady force ``F = v T (1 - gamma) / K_a``. Instead of the retract,
the free-space check, the lateral move above the plate and the re-approach (a "hop", whose
lateral move near the plate the obstacle guard of control/motion/free_space.py caps at 4 mm/s), the
:class:`SlideController` keeps the GAC pressing on z and moves the x, y reference in a straight
line from the start to the aim,

    o(t) = s(t) u_hat,   u_hat = (aim - start) / |aim - start|,   0 <= s <= L = |aim - start|,

with a trapezoidal speed profile (acceleration ``a = u / 0.05 s`` up to the slide speed ``u``,
``insertion.slide_speed_m_s``, and braking ``ds/dt <= sqrt(2 a (L - s))`` so it stops at the aim).
Friction is the plate's (mu Fz laterally, the simulator's own law); the lateral force is in the
descent's |F|, so in the force limit and the largest force. As in spiral search
(:mod:`insertkit.control.laws.spiral`):

* ``s`` advances only while the lateral force stays below ``max(2 mu, 0.6) F`` (the peg is not
  caught on an edge or an obstacle: the reference waits, so the arm leans on it with at most its
  lateral stiffness times the lag, and the supervisor stops it on the force limit);
* when Fz first vanishes the peg is dropping into the hole: ``s`` is held from then on (latched),
  so the peg goes straight down instead of being dragged into the bore wall.

:func:`slide_attempt` runs the slide as a supervised :func:`~insertkit.control.motion.descent.run_descent`
(the supervisor, the force-limit stop with its reason, the depth test) and ends it inserted, on a
fault, blocked (``force_limit``: it backs off and retracts), or, where the aim missed, with a new
reading from a fresh touchdown there (the loop goes on with it: the one-shot's sign steps).

Safety, measured (simulated UR5e, a rigid box on the plate across the path, the true contact force
over every physics substep while on the plate, 4 directions): the slide strikes the box like a
free-space move at its speed, ``F ~ v sqrt(k m)`` (control/motion/free_space.py), its contact with the plate
adding nothing that softens it: 10.5-20.5 N at 2 mm/s, 11.6-34.2 N at 4 mm/s, 15.9-62.8 N at
10 mm/s (the arm's x axis the stiffest). So the obstacle-safe slide speed is 2 mm/s (the guard's
``safety.contact_safe_speed_m_s``), below the guarded hop's 4 mm/s, and the slide is not the
one-shot's default motion (``insertion.oneshot_motion``). Spiral search's 10 mm/s in contact meets
the same box at 28-59 N (the measurement is recorded in CHANGELOG.md). Where the path stays inside
the clear zone about the estimate (``safety.clear_radius_m``, :mod:`insertkit.control.safety.clear_zone`: nothing but the plate
there) the slide runs at its own speed; a path that leaves it, at most ``safety.contact_safe_speed_m_s``.

Frames: base frame, m and s; the wrench is the contact wrench on the peg in the base frame (N).
The controller sees numbers only (no simulator).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from insertkit.config import Config
from insertkit.control.insertion import moves
from insertkit.control.insertion.moves import DescentResult
from insertkit.control.insertion.result import PhaseClock
from insertkit.control.laws.press_track import SlideLaw
from insertkit.control.safety.speed_policy import SpeedPolicy
from insertkit.control.safety.supervisor import SafetySupervisor
from insertkit.reasons import Reason
from insertkit.robot import Robot

__all__ = ["SLIDE_RAMP_S", "SlideController", "slide_attempt", "slide_duration_s"]

#: time (s) to reach the slide speed from rest (and to brake from it): the guard's ramp (motion.py)
SLIDE_RAMP_S = 0.05
#: after the path ends the slide waits this long (s) for a drop that is under way
_SETTLE_S = 0.05
#: the tip this far below where the slide started: the peg is dropping into the hole (m); a resting
#: peg sinks 9-18 um (control/insertion/finishes/local_search.py's DROP_M is 40 um)
_DROP_M = 2e-4
#: after a blocked slide the peg backs off the obstacle this far (m) before it lifts
_BACK_OFF_M = 5e-4
#: how long (s) the slide may pause on a lateral load (an edge) beyond its path time
_PAUSE_SLACK_S = 0.2


def slide_duration_s(length_m: float, speed_m_s: float) -> float:
    """Time (s) of a trapezoidal path of ``length_m`` at peak ``speed_m_s`` with ramps of
    :data:`SLIDE_RAMP_S` (triangular when it is too short to reach the speed)."""
    a = speed_m_s / SLIDE_RAMP_S
    if length_m <= speed_m_s * SLIDE_RAMP_S:  # never at full speed: accelerate to the middle, brake
        return 2.0 * math.sqrt(length_m / a)
    return length_m / speed_m_s + SLIDE_RAMP_S


class SlideController(SlideLaw):
    """Press with the GAC on z and slide x, y from the start to the aim (module docstring): the
    press-and-track law on a line, with the arguments of
    :class:`~insertkit.control.laws.press_track.SlideLaw`."""


def slide_attempt(
    robot: Robot,
    config: Config,
    *,
    aim_xy: ArrayLike,
    speed_m_s: float,
    supervisor: SafetySupervisor,
    clock: PhaseClock,
    surface_z_m: float | None,
    hole_xy_m: ArrayLike,
    retract_height_m: float | None = None,
) -> DescentResult:
    """Slide the resting peg from its commanded x, y to ``aim_xy`` (2,) in contact (m): one attempt.

    The robot must be resting on the plate, tared (the tare of the descent that put it there).
    The sliding descent (:class:`SlideController` under ``run_descent``: the supervisor, the depth
    test) ends

    * inserted, or on a supervisor fault (``run_descent`` stopped and retracted);
    * with the peg dropping: a plain GAC descent finishes it;
    * blocked: the path did not reach the aim within its time plus :data:`_PAUSE_SLACK_S` of
      pauses (an obstacle or an edge holds the peg at the slide's lateral limit): ``force_limit``
      with its detail; the arm stops and retracts (supervised);
    * at the aim without a drop (the estimate missed): a vertical retract to ``retract_height_m``
      (default ``descent.retract_height_m``; not capped by the obstacle guard, it leads away from
      the plate), the free-space drift check, a tare and a descent in place (the surface known)
      whose reading is the attempt's, as the model was trained on (a touchdown, not a reading
      under the slide's lateral friction).

    ``surface_z_m``: the plate height measured by the earlier contact, ``hole_xy_m``: the camera's
    estimate (the plate's centre for the over-plate test). The robot time goes to ``clock``:
    ``slide`` until the drop (or the end of the path), then ``final_descent``; a miss's
    ``retract``, ``free_space_check``, ``reapproach`` and ``contact``.

    Returns:
        The attempt as one :class:`DescentResult`: the last descent's ending, reading and trace,
        the largest |F| of all, their summed duration.
    """
    st = robot.read()
    start = st.commanded_position[:2].copy()
    # beyond the clear zone an obstacle may stand on the plate: the guard's contact-safe cap
    speed_m_s = SpeedPolicy.with_zone(config, moves.clear_zone(config, hole_xy_m)).along(start, aim_xy, speed_m_s)
    ctrl = SlideController(config, start_xy=start, aim_xy=aim_xy, speed_m_s=speed_m_s)
    path_s = slide_duration_s(ctrl.length_m, speed_m_s) if ctrl.length_m > 0 else 0.0
    res = moves.descend(
        robot, config, target_xy=start, law=ctrl, supervisor=supervisor, stop_on_steady=False,
        max_duration_s=path_s + _SETTLE_S + _PAUSE_SLACK_S, surface_z_m=surface_z_m, hole_xy_m=hole_xy_m,
    )  # fmt: skip
    tick = ctrl.drop_tick
    n = res.trace.time_s.shape[0]
    slide_s = res.duration_s if tick is None or tick >= n else float(res.trace.time_s[tick])
    clock.descent(res, before="slide", after="final_descent", split_s=slide_s)
    if res.inserted or res.faulted:
        return res
    # a drop is the tip going down into the hole, not only Fz vanishing (a strike can lift the peg)
    dropped = ctrl.dropped and float(robot.read().position[2]) < float(st.position[2]) - _DROP_M
    if not dropped and not ctrl.reached:
        robot.stop()
        detail = (
            f"slide blocked {1e3 * (ctrl.length_m - ctrl.s):.1f} mm short of its aim: lateral |F| over "
            f"{ctrl.max_lateral_force_n:.1f} N (an obstacle or an edge)"
        )
        # back off the obstacle before lifting: a vertical retract with the peg's side on a rigid face
        # chatters (62 N true substep peaks on the simulated UR5e, 9 N sensed)
        here = robot.read().position
        back = np.array([here[0], here[1], here[2]]) - np.concatenate([_BACK_OFF_M * ctrl.unit, [0.0]])
        mv = moves.move(robot, back, config, speed_m_s=speed_m_s, settle_s=0.0)
        f_max = max(res.max_force_n, mv.max_force_n)
        mv2 = moves.fault_retract(robot, config, Reason.FORCE_LIMIT)
        f_max = max(f_max, 0.0 if mv2 is None else mv2.max_force_n)
        clock.mark("retract")
        return dataclasses.replace(res, reason=Reason.FORCE_LIMIT, fault_detail=detail, steady_wrench=None, max_force_n=f_max)
    total_s, f_max = res.duration_s, res.max_force_n
    if dropped:  # going in: finish the depth
        after = moves.descend(robot, config, supervisor=supervisor, surface_z_m=surface_z_m, hole_xy_m=hole_xy_m)
        clock.descent(after, before="final_descent", after="final_descent")
    else:  # missed: read again from a fresh touchdown at the aim
        mv = moves.lift(robot, config, height_m=retract_height_m, speed_m_s=config.insertion.oneshot_move_speed_m_s,
                     settle_s=0.0)  # fmt: skip
        clock.mark("retract")
        f_max = max(f_max, mv.max_force_n)
        if not mv.completed:
            if mv.reason != Reason.FORCE_LIMIT:
                moves.fault_retract(robot, config, mv.reason)
                clock.mark("retract")
            return dataclasses.replace(res, reason=Reason(mv.reason), max_force_n=f_max, steady_wrench=None)
        drift = moves.drift_check(robot, supervisor)
        clock.mark("free_space_check")
        if drift is not None:
            return dataclasses.replace(res, reason=Reason.DRIFT, max_force_n=f_max, steady_wrench=None)
        robot.tare()
        after = moves.descend(robot, config, target_xy=aim_xy, supervisor=supervisor, surface_z_m=surface_z_m,
                              hole_xy_m=hole_xy_m)  # fmt: skip
        clock.descent(after, before="reapproach", after="final_descent" if after.inserted else "contact")
    return dataclasses.replace(after, max_force_n=max(f_max, after.max_force_n), duration_s=total_s + after.duration_s)
