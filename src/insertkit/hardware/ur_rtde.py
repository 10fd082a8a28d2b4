"""A real Universal Robots arm through ur_rtde (backend "ur-rtde"). NOT VERIFIED ON HARDWARE.

Written against ur_rtde 1.6 (``pip install 'insertkit[ur]'``; the module names ``rtde_control`` /
``rtde_receive`` and every method used here were checked against the installed binding). Tested
against a stand-in object with ur_rtde's method names (tests/test_ur_rtde.py) and, through the real
ur_rtde client, against ``insertkit ur-emulator`` (tests/test_ur_emulator.py; docs/ur_emulator.md
says what it does not model). An integration test runs when ``INSERTKIT_UR_HOST`` names a
reachable robot or URSim.

Why servoL, not forceMode
-------------------------
insertkit's controllers (the GAC, eq. 1) *are* the force loop: they read the wrench and command a
TCP position every tick, over the robot's own stiffness controller, exactly as on the paper's
arm. servoL streams those positions at the servo rate; the UR's joint position loop is then the
"stiffness controller", very stiff rather than the paper's 10/10/2 N/mm, so the GAC's contact
force follows from its own gain (the steady force ``v T (1 - gamma) / K_a`` does not depend on
the robot's stiffness) but transients are harsher: set the robot's own force limit (below).
forceMode would hand the force loop to the robot (its own damping and gain scaling, a different
law from the paper's) and, used while a trajectory is streamed, snaps back to the last pose
(Universal_Robots_ROS_Driver PR #707); a backend with a compliant servo (a Franka's impedance
controller) fits the paper better.

Frames and units
----------------
* Positions: insertkit's base frame is the UR base frame shifted by ``robot.rtde.plate_origin_m``
  (the plate-top point that insertkit calls (0, 0, 0), measured in the UR base frame, axes
  parallel): ``p_ur = p + plate_origin``.
* Orientation: the peg frame (z up the peg, insertkit's convention) is the UR TCP frame (z out of
  the flange, pointing down) turned by pi about its x axis.
* Wrench: ``getActualTCPForce`` (N, N*m) is expressed in base axes at the TCP, so the state has
  ``sensor_rotation = I`` and ``sensor_offset = 0``; ``robot.rtde.force_sign`` (+1 or -1) makes it
  the force *on the peg from the world* (Fz > 0 when the plate pushes up): verify it in the dry
  run (README, "Running on a real arm").

Faults
------
What each looks like through the real client (ur_rtde 1.6.5 against insertkit's UR controller
emulator, ``insertkit ur-emulator``; NOT verified on a real arm):

* a protective or emergency stop: the receive interface's ``isProtectiveStopped`` /
  ``isEmergencyStopped`` -> ``Health.PROTECTIVE_STOP`` (the supervisor's ``sensor_fault``);
  ur_rtde's ``servoL`` and ``zeroFtSensor`` then return False (the control script stopped with
  the program), which is not an error here: the read reports the stop. A connection made while
  the robot is stopped raises RobotConnectionError (unlock it first);
* a command refused for another reason (False with no stop: the control script is not running)
  -> RobotConnectionError naming the host;
* a lost connection: ur_rtde raises RuntimeError from a command once its own reconnection fails
  -> RobotConnectionError naming the host; the receive side (``isConnected`` False) is
  reconnected once when the RTDE port answers, else RobotConnectionError. The CLI then stops
  with one line and exit code 2; a collection keeps its finished trials and resumes. The stop
  calls on the way out are skipped once the link is known lost (ur_rtde would spend seconds
  reconnecting for each);
* a read that raises on a live link -> ``Health.SENSOR_FAULT`` and the sequence number frozen;
* a stale stream (``getTimestamp`` not advancing) -> the sequence number frozen, so the
  supervisor latches ``stale`` after ``safety.stale_ticks`` ticks (5 ticks are 10 ms at 500 Hz:
  on a loaded, non-real-time client machine packets arrive in bursts; raise it there);
* any exception while commanding: ``servoStop`` and ``stopScript``, then the exception propagates.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import socket
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from insertkit.config import Config
from insertkit.errors import ConfigError, RobotConnectionError
from insertkit.robot import Health, Robot, RobotState

#: the port RTDE listens on (Universal Robots' RTDE guide)
RTDE_PORT = 30004
_FLIP = Rotation.from_euler("x", math.pi)  # peg frame <-> UR TCP frame


#: interfaces abandoned to a ur_rtde call that missed its deadline (kept alive, see :func:`_never_free`)
_ABANDONED: list[Any] = []


def _never_free(iface: Any) -> None:
    """Keep ``iface`` alive to the process's end, past interpreter shutdown: a ur_rtde call that missed
    its deadline still runs on it, and its C++ destructor (disconnect, thread joins) would run
    under that call."""
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(iface))
    _ABANDONED.append(iface)


def abandoned_interfaces() -> int:
    """How many ur_rtde interfaces this process abandoned to a call still blocked in their C++ threads:
    a process with any should end without running the library's static destructors under them
    (:func:`insertkit.cli.run` then ends with ``os._exit``)."""
    return len(_ABANDONED)


def _check_reachable(host: str, timeout_s: float) -> None:
    """Open and close a TCP connection to the RTDE port, or raise RobotConnectionError in <= timeout_s."""
    try:
        with socket.create_connection((host, RTDE_PORT), timeout=timeout_s):
            pass
    except OSError as exc:
        raise RobotConnectionError(
            f"robot.host: no UR robot reachable at {host!r} (RTDE port {RTDE_PORT}, {timeout_s:g} s timeout): {exc}"
        ) from exc


def check_config(config: Config) -> None:
    """Settings this backend cannot run with (ConfigError, one line).

    * ``robot.host`` must be set;
    * ``robot.control_rate_hz`` must not exceed the RTDE rate;
    * ``safety.mismatch_tolerance_n`` must be 0: the supervisor's cross-check compares the sensor's
      Fz with ``Kz (z - z_c)`` of a *compliant* stiffness controller (``robot.stiffness_n_per_mm``);
      a UR's position servo is stiff, the tip stays on its command, so every steady contact (9 N
      against an implied ~0 N) would stop as ``sensor_mismatch`` after ``safety.mismatch_ticks``
      (tests/test_ur_rtde.py shows it on the stiff stand-in).
    """
    r = config.robot
    if not r.host:
        raise ConfigError("robot.host must name the robot (IP or host name) for robot.backend = 'ur-rtde'")
    if r.control_rate_hz > r.rtde.frequency_hz:
        raise ConfigError(
            f"robot.control_rate_hz ({r.control_rate_hz:g}) must not exceed robot.rtde.frequency_hz "
            f"({r.rtde.frequency_hz:g}): servoL cannot be streamed faster than the robot's RTDE rate"
        )
    if config.safety.mismatch_tolerance_n > 0:
        raise ConfigError(
            "robot.backend = 'ur-rtde' needs safety.mismatch_tolerance_n = 0: the stiffness cross-check assumes a "
            "compliant controller and a UR's position servo is stiff (every steady contact would stop as sensor_mismatch)"
        )


def preflight(config: Config) -> None:
    """Before any work (the CLI's probe, collect, evaluate): :func:`check_config`, ur_rtde is
    installed, and the host's RTDE port answers within ``robot.rtde.connect_timeout_s``. Moves nothing.

    Raises:
        ConfigError: a setting of :func:`check_config`, or ur_rtde not installed.
        RobotConnectionError: nothing answers at the host in time.
    """
    check_config(config)
    r = config.robot
    try:
        import rtde_control  # type: ignore[import-not-found,unused-ignore]  # noqa: F401
        import rtde_receive  # type: ignore[import-not-found,unused-ignore]  # noqa: F401
    except ImportError:
        raise ConfigError("robot.backend = 'ur-rtde' needs the ur_rtde library: pip install 'insertkit[ur]'") from None
    assert r.host  # check_config
    _check_reachable(r.host, r.rtde.connect_timeout_s)


def _connect(host: str, frequency_hz: float) -> tuple[Any, Any]:
    """The ur_rtde control and receive interfaces for ``host`` (imported lazily)."""
    try:
        import rtde_control  # type: ignore[import-not-found,unused-ignore]
        import rtde_receive  # type: ignore[import-not-found,unused-ignore]
    except ImportError as exc:
        raise ConfigError(
            "robot.backend = 'ur-rtde' needs the ur_rtde library: pip install 'insertkit[ur]'"
        ) from exc
    receive = control = None
    try:
        receive = rtde_receive.RTDEReceiveInterface(host, frequency_hz)
        control = rtde_control.RTDEControlInterface(host, frequency_hz)
    except Exception as exc:  # noqa: BLE001 - pybind11 maps ur_rtde's C++ errors to RuntimeError (and others)
        if receive is not None:
            with contextlib.suppress(Exception):
                receive.disconnect()
        raise RobotConnectionError(f"robot.host: ur_rtde could not connect to {host!r}: {_one_line(exc)}") from exc
    return control, receive


def _one_line(exc: BaseException) -> str:
    """An exception's text on one line (ur_rtde's messages span several)."""
    return " ".join(str(exc).split()) or type(exc).__name__


class UrRtdeRobot(Robot):
    """A UR arm (CB3 or e-Series) through ur_rtde; see the module docstring.

    Args:
        config: the configuration; ``robot.host`` (required), ``robot.rtde``, ``robot.control_rate_hz``.
        seed: unused (a real robot draws no random numbers); kept for the factory's signature.
        control, receive: ur_rtde interfaces already connected (tests pass a stand-in); None
            connects to ``robot.host``.

    Raises:
        ConfigError: a setting :func:`check_config` refuses (no host, the control rate above the
            RTDE rate, the stiffness cross-check armed), or ur_rtde not installed.
        RobotConnectionError: nothing answers at the host within ``robot.rtde.connect_timeout_s``.
    """

    def __init__(self, config: Config, *, seed: int = 0, control: Any = None, receive: Any = None) -> None:
        del seed
        r = config.robot
        self.config = config
        self._rt = r.rtde
        check_config(config)
        self._dialled = control is None or receive is None  # injected interfaces have no port to check
        if control is None or receive is None:
            assert r.host  # check_config
            _check_reachable(r.host, r.rtde.connect_timeout_s)
            control, receive = _connect(r.host, r.rtde.frequency_hz)
        self._c = control
        self._r = receive
        self._period = r.control_period_s
        self._origin = np.asarray(r.rtde.plate_origin_m, dtype=float)
        self._sign = float(r.rtde.force_sign)
        self._tared = False
        self._seq = 0
        self._last_stamp: float | None = None
        self._connected = True
        self._servoing = False
        self._busy: list[Any] = []  # interfaces with a blocking call that missed its deadline, still running
        self._cmd_p = np.full(3, np.nan)
        self._cmd_q = np.array([1.0, 0.0, 0.0, 0.0])
        self._host = r.host or "the robot"
        st = self._raw()
        if not self._connected:
            self._halt()
            raise RobotConnectionError(f"robot.host: the RTDE stream from {r.host!r} gave no state")
        if st[4] & Health.PROTECTIVE_STOP:
            self.close()
            raise RobotConnectionError(
                f"robot.host: the robot at {r.host!r} is in a protective or emergency stop: find the cause, then "
                "unlock it (pendant, or the dashboard's 'unlock protective stop') and run again"
            )
        self._cmd_p = st[0].copy()
        self._cmd_q = st[1].copy()

    # ------------------------------------------------------------------ Robot interface
    @property
    def control_period_s(self) -> float:
        """Control period T (s): ``1 / robot.control_rate_hz`` (500 Hz suits an e-Series)."""
        return self._period

    def read(self) -> RobotState:
        """The latest RTDE state, mapped to insertkit's frames and Health flags."""
        pos, quat, wrench, stamp, health = self._raw()
        return RobotState(
            time_s=stamp,
            seq=self._seq,
            position=pos,
            orientation=quat,
            wrench=wrench,
            commanded_position=self._cmd_p.copy(),
            wrench_frame="sensor",
            sensor_rotation=np.eye(3),
            sensor_offset=np.zeros(3),
            health=health,
        )

    def command(self, position: ArrayLike, orientation: ArrayLike | None = None) -> None:
        """Stream the TCP pose with servoL for one control period (blocks for it).

        Raises:
            ValueError: a non-finite pose, or a jump over ``robot.rtde.max_step_m`` from the last
                command (the arm is stopped first).
        """
        try:
            p = np.asarray(position, dtype=float).reshape(3)
            if not np.all(np.isfinite(p)):
                raise ValueError(f"command position must be finite (got {p.tolist()})")
            jump = float(np.linalg.norm(p - self._cmd_p))
            if jump > self._rt.max_step_m:
                raise ValueError(
                    f"commanded TCP jump {jump * 1e3:.2f} mm exceeds robot.rtde.max_step_m "
                    f"({self._rt.max_step_m * 1e3:g} mm) in one tick"
                )
            if orientation is not None:
                q = np.asarray(orientation, dtype=float).reshape(4)
                if not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
                    raise ValueError(f"orientation must be a finite non-zero quaternion (got {q.tolist()})")
                self._cmd_q = q / np.linalg.norm(q)
            self._cmd_p = p
            pose = self._ur_pose(p, self._cmd_q)
            self._require_link("servoL")
            t0 = self._c.initPeriod()
            try:
                accepted = self._c.servoL(pose, 0.0, 0.0, self._period, self._rt.servo_lookahead_s, self._rt.servo_gain)
            except RuntimeError as exc:  # ur_rtde lost the link and could not reconnect (or a state read failed)
                self._connected = self._link_up()
                raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r} (servoL: {_one_line(exc)})") from exc
            self._servoing = True
            if accepted is False:
                self._refused("servoL")
            self._c.waitPeriod(t0)
        except BaseException:
            self._halt()
            raise

    def tare(self) -> None:
        """Zero the robot's F/T sensor (``zeroFtSensor``) at the current free-space load."""
        try:
            self._require_link("zeroFtSensor", blocking=True)
            try:
                done = self._blocking("zeroFtSensor", self._c.zeroFtSensor)
            except RuntimeError as exc:
                self._connected = self._link_up()
                raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r} (zeroFtSensor: {_one_line(exc)})") from exc
            if done is False:
                self._refused("zeroFtSensor")
                return  # a protective stop: the read says so and the supervisor stops the trial
        except BaseException:
            self._halt()
            raise
        self._tared = True

    def stop(self) -> None:
        """Stop servoing (``servoStop``) and hold the measured pose until the next command."""
        if self._servoing and not self._link_up():
            self._servoing = False  # a lost link: nothing to stop here; the read below raises
            self._connected = False
        if self._servoing:
            if not self._port_answers():  # gone, though isConnected has not seen it: servoStop would wait 300 s
                self._servoing = False
                self._connected = False
                raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r} (servoStop: RTDE port closed)")
            try:
                self._blocking("servoStop", self._c.servoStop)
            except RuntimeError as exc:
                self._connected = self._link_up()
                raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r} (servoStop: {_one_line(exc)})") from exc
            self._servoing = False
        pos, quat, *_ = self._raw()
        self._cmd_p, self._cmd_q = pos, quat

    def close(self) -> None:
        """Stop the arm and the control script, then disconnect both interfaces. After a lost link
        both are abandoned (:func:`_never_free`) instead of destroyed: their C++ destructors join
        the library's threads on a dead connection, and the program ends with ``os._exit``
        (:func:`insertkit.cli.run`) rather than run them."""
        self._halt()
        lost = not self._link_up()
        for name, iface in (("control", self._c), ("receive", self._r)):
            if iface in self._busy:
                continue  # a call still runs on it: disconnecting would wait for that call
            try:
                self._blocking(f"disconnect ({name})", iface.disconnect, on=iface)
            except Exception:  # noqa: BLE001 - closing must not raise over the original error
                pass
            if lost and iface not in self._busy:
                self._busy.append(iface)
                _never_free(iface)

    # ------------------------------------------------------------------ hand guiding and reach
    def teach_mode(self) -> None:
        """Hand the arm to the operator (:class:`~insertkit.robot.HandGuiding`): ``servoStop`` if it was
        servoing, then ur_rtde's ``teachMode`` (the UR's freedrive: gravity compensated, every joint free)."""
        try:
            if self._servoing:
                self._blocking("servoStop", self._c.servoStop)
                self._servoing = False
            self._blocking("teachMode", self._c.teachMode)
        except BaseException:
            self._halt()
            raise

    def end_teach_mode(self) -> None:
        """``endTeachMode``; the next command starts from the measured pose (no jump to an old target)."""
        try:
            self._blocking("endTeachMode", self._c.endTeachMode)
        finally:
            pos, quat, *_ = self._raw()
            self._cmd_p, self._cmd_q = pos, quat

    def teach_tick(self) -> None:
        """Wait one control period (``initPeriod`` / ``waitPeriod``) while the operator guides the arm."""
        try:
            self._c.waitPeriod(self._c.initPeriod())
        except BaseException:
            try:
                self._blocking("endTeachMode", self._c.endTeachMode)
            finally:
                self._halt()
            raise

    def within_reach(self, position: ArrayLike) -> bool:
        """``isPoseWithinSafetyLimits`` of the TCP at ``position`` (3,) (m, insertkit's frame) with the peg
        vertical: the controller's own kinematics and its configured safety planes and limits."""
        p = np.asarray(position, dtype=float).reshape(3)
        pose = self._ur_pose(p, np.array([1.0, 0.0, 0.0, 0.0]))
        return bool(self._blocking("isPoseWithinSafetyLimits", lambda: self._c.isPoseWithinSafetyLimits(pose)))

    # ------------------------------------------------------------------ internals
    def _require_link(self, what: str, *, blocking: bool = False) -> None:
        """RobotConnectionError unless the control interface holds its connection. ur_rtde's own
        answer to a lost link is silent: a real-time command (servoL) is dropped and reported sent,
        a blocking one (servoStop, zeroFtSensor) waits for the script's answer on a state that no
        longer updates (UR_EXECUTION_TIMEOUT, 300 s). So a ``blocking`` call also needs the RTDE
        port to answer: isConnected can lag a controller that has gone away."""
        if not self._link_up() or (blocking and not self._port_answers()):
            self._connected = False
            raise RobotConnectionError(
                f"robot.host: lost the UR at {self._host!r} ({what}: ur_rtde's control interface is disconnected)"
            )

    def _blocking(self, what: str, call: Callable[[], Any], *, on: Any = None) -> Any:
        """``call()`` (a blocking ur_rtde command on the control interface, or ``on``) with a deadline of
        ``robot.rtde.command_timeout_s``. ur_rtde's blocking commands wait for the control script's
        answer; when the controller goes away during one, ur_rtde reconnects and waits again for
        minutes. The call runs in a thread of its own (ur_rtde releases the GIL while it waits); a
        missed deadline is a lost link (RobotConnectionError naming the host), the still-running call
        is left to the process's end and its interface is never used or freed again."""
        iface = self._c if on is None else on
        if iface in self._busy:
            raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r} ({what}: an earlier command never returned)")
        done: dict[str, Any] = {}

        def run() -> None:
            try:
                done["value"] = call()
            except BaseException as exc:  # noqa: BLE001 - re-raised in the caller's thread
                done["error"] = exc

        worker = threading.Thread(target=run, name=f"ur_rtde {what}", daemon=True)
        worker.start()
        worker.join(self._rt.command_timeout_s)
        if worker.is_alive():
            self._connected = False
            self._servoing = False
            self._busy.append(iface)
            _never_free(iface)
            raise RobotConnectionError(
                f"robot.host: lost the UR at {self._host!r} ({what}: no answer within "
                f"robot.rtde.command_timeout_s = {self._rt.command_timeout_s:g} s)"
            )
        if "error" in done:
            raise done["error"]
        return done.get("value")

    def _link_up(self) -> bool:
        """The control interface still holds its RTDE connection (after a command raised)."""
        try:
            return bool(self._c.isConnected())
        except Exception:  # noqa: BLE001
            return False

    def _port_answers(self) -> bool:
        """The controller's RTDE port accepts a TCP connection within robot.rtde.connect_timeout_s (1 s at most)."""
        if not self._dialled:
            return True
        try:
            _check_reachable(self._host, min(self._rt.connect_timeout_s, 1.0))
        except RobotConnectionError:
            return False
        return True

    def _refused(self, what: str) -> None:
        """ur_rtde returned False: a protective or emergency stop (the next read reports it; the supervisor
        stops the trial), else the control script is not running on the controller (RobotConnectionError)."""
        if not self._port_answers():  # the controller went away under the command
            self._connected = False
            raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r} ({what} refused, RTDE port closed)")
        try:
            stopped = bool(self._r.isProtectiveStopped()) or bool(self._r.isEmergencyStopped())
        except Exception:  # noqa: BLE001 - no answer is a lost link
            stopped = False
        if not stopped:
            raise RobotConnectionError(
                f"robot.host: the UR at {self._host!r} refused {what}: its ur_rtde control script is not running "
                "(stopped from the pendant or the dashboard, or a program error)"
            )

    def _halt(self) -> None:
        """servoStop then stopScript, each even if the other fails (called on any exception). Skipped when
        the link is known lost: ur_rtde would try to reconnect for each call (seconds) to an arm it cannot reach."""
        if not self._connected or not self._link_up() or not self._port_answers():
            # ur_rtde's isConnected can lag a dead peer: a stop sent then reconnects (dashboard
            # timeouts, seconds each) to a controller that is gone
            self._connected = False
            self._servoing = False
            return
        for what, call in (("servoStop", self._c.servoStop), ("stopScript", self._c.stopScript)):
            try:
                self._blocking(what, call)
            except Exception:  # noqa: BLE001 - a stop must not mask the original exception
                pass
        self._servoing = False

    def _reconnect(self) -> None:
        """One reconnection of the receive interface, or RobotConnectionError naming the host."""
        try:
            _check_reachable(self._host, self._rt.connect_timeout_s)
            ok = bool(self._r.reconnect())
        except Exception as exc:  # noqa: BLE001 - RobotConnectionError or ur_rtde's RuntimeError
            self._connected = False
            raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r}: {_one_line(exc)}") from exc
        if not ok or not self._r.isConnected():
            self._connected = False
            raise RobotConnectionError(f"robot.host: lost the UR at {self._host!r}: the RTDE stream did not come back")

    def _ur_pose(self, p: np.ndarray, quat: np.ndarray) -> list[float]:
        """UR pose [x, y, z, rx, ry, rz] (m, axis-angle) of the TCP for peg position p and quat (w, x, y, z)."""
        w, x, y, z = quat
        r_tcp = Rotation.from_quat([x, y, z, w]) * _FLIP
        return [*(p + self._origin).tolist(), *r_tcp.as_rotvec().tolist()]

    def _raw(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, Health]:
        """Pose (3,), quat (4,), wrench (6,), timestamp and health from the receive interface.

        A lost link is reconnected once (ur_rtde's ``reconnect``, tried only when the RTDE port
        answers within ``robot.rtde.connect_timeout_s``); when that fails it raises
        RobotConnectionError naming the host (the run stops with one line, exit 2, and a
        collection resumes later). A read that fails on a link that is up returns the last
        command as the pose, a zero wrench, the last timestamp and ``SENSOR_FAULT``; the
        sequence number does not advance.
        """
        health = Health.OK if self._tared else Health.NOT_TARED
        if not self._r.isConnected():
            self._reconnect()
        try:
            tcp = np.asarray(self._r.getActualTCPPose(), dtype=float).reshape(6)
            force = np.asarray(self._r.getActualTCPForce(), dtype=float).reshape(6) * self._sign
            stamp = float(self._r.getTimestamp())
            stopped = bool(self._r.isProtectiveStopped()) or bool(self._r.isEmergencyStopped())
        except Exception:  # noqa: BLE001 - any failure of the link is a lost connection
            self._connected = False
            stamp_last = float("nan") if self._last_stamp is None else self._last_stamp
            return self._cmd_p.copy(), self._cmd_q.copy(), np.zeros(6), stamp_last, health | Health.SENSOR_FAULT
        self._connected = True
        if stopped:
            health |= Health.PROTECTIVE_STOP
        if self._last_stamp is None or stamp > self._last_stamp:
            self._seq += 1  # a fresh packet; a stale stream keeps the number (supervisor: "stale")
            self._last_stamp = stamp
        r_peg = Rotation.from_rotvec(tcp[3:6]) * _FLIP
        x, y, z, w = r_peg.as_quat()
        quat = np.array([w, x, y, z]) if w >= 0 else -np.array([w, x, y, z])
        return tcp[:3] - self._origin, quat, force, stamp, health
