"""The UR controller emulator: its protocol pieces without physics, its arm against analysis, and the
unmodified ur_rtde client (1.6.5) driving probe and collect through it over TCP on loopback.

The emulator is a test instrument; nothing here is verified on a real UR. Each test that starts an
emulator process gives it its own loopback address (127.23.0.x) and a bounded ``--duration``.
"""

from __future__ import annotations

import json
import math
import re
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from insertkit.config import Config, load_config
from insertkit.emulation import dashboard as dash
from insertkit.emulation import rtde_wire as wire
from insertkit.emulation.control_script import DONE, READY, ControlScript, Registers, register_offset
from insertkit.emulation.ur_emulator import check_host, tick_statistics
from insertkit.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "ur_emulator.toml"


# --------------------------------------------------------------------------- RTDE wire format
def test_recipe_round_trip_and_unknown_fields() -> None:
    r = wire.negotiate(3, ["input_int_register_0", "input_double_register_0", "input_double_register_1"], wire.INPUT_TYPES)
    assert r.types == ("INT32", "DOUBLE", "DOUBLE") and r.valid
    msg = r.pack({"input_int_register_0": 24, "input_double_register_0": 0.5, "input_double_register_1": -1.25})
    size, cmd = wire.HEADER.unpack(msg[:3])
    assert size == len(msg) == 3 + 1 + 4 + 16 and cmd == wire.DATA_PACKAGE and msg[3] == 3
    assert r.unpack(msg[4:]) == {"input_int_register_0": 24, "input_double_register_0": 0.5, "input_double_register_1": -1.25}
    bad = wire.negotiate(1, ["actual_TCP_force", "no_such_field"], wire.OUTPUT_TYPES)
    assert not bad.valid and bad.types == ("VECTOR6D", "NOT_FOUND")
    reply = wire.setup_reply(wire.SETUP_OUTPUTS, bad)
    assert reply[3] == 0 and b"NOT_FOUND" in reply  # ur_rtde raises on NOT_FOUND
    with pytest.raises(wire.ProtocolError):
        r.unpack(b"\x00" * 5)


def test_output_types_are_the_ones_ur_rtde_decodes() -> None:
    # ur_rtde's robot_state.cpp: 3-vectors, unsigned bits, int32 modes (a wrong type shifts every later field)
    t = wire.OUTPUT_TYPES
    assert t["actual_tool_accelerometer"] == "VECTOR3D" and t["payload_cog"] == "VECTOR3D"
    assert t["runtime_state"] == t["robot_status_bits"] == t["safety_status_bits"] == "UINT32"
    assert t["robot_mode"] == t["safety_mode"] == t["output_int_register_0"] == "INT32"
    assert t["joint_mode"] == "VECTOR6INT32" and t["actual_digital_input_bits"] == "UINT64"
    assert wire.split_names(b"timestamp,actual_q,") == ["timestamp", "actual_q"]


# --------------------------------------------------------------------------- dashboard
def test_dashboard_answers_what_ur_rtde_checks() -> None:
    stopped: list[bool] = []
    st = dash.DashboardState(actions={"stop": lambda: stopped.append(True)})
    assert re.search(r"\d+.\d+.\d+.\d+", dash.answer("PolyscopeVersion", st))  # ur_rtde's regex
    assert dash.answer("get serial number", st).isdigit()
    assert dash.answer("is in remote control", st) == "true"
    assert dash.answer("stop", st) == "Stopped" and stopped
    assert dash.answer("load x.urp", st).startswith("Loading program:") and dash.answer("play", st) == "Starting program"
    assert dash.answer("quit", st) is None
    assert dash.answer("frobnicate", st).startswith("could not understand")


def test_dashboard_refuses_to_unlock_a_fresh_protective_stop() -> None:
    unlocked: list[bool] = []
    st = dash.DashboardState(safety_mode=3, protective_stop_time_s=10.0, now_s=12.0, actions={"unlock": lambda: unlocked.append(True)})
    assert dash.answer("unlock protective stop", st).startswith("Cannot unlock") and not unlocked
    st.now_s = 15.5
    assert dash.answer("unlock protective stop", st) == "Protective stop releasing" and unlocked


# --------------------------------------------------------------------------- the control script's register protocol
class ScriptedArm:
    """Records what the control script asks of the arm (no physics)."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def servo_l(self, pose, lookahead_s, gain) -> None:  # noqa: ANN001
        self.calls.append(("servo_l", tuple(pose), lookahead_s, gain))

    def servo_stop(self) -> None:
        self.calls.append(("servo_stop",))

    def zero_ft(self) -> None:
        self.calls.append(("zero_ft",))

    def set_teach(self, on: bool) -> None:
        self.calls.append(("teach", on))

    def trigger_protective_stop(self, reason: str) -> None:
        self.calls.append(("pstop", reason))


def _script(program: str = "rtde_cmd() signal_ready() reg_offset_int = 0") -> tuple[ControlScript, Registers, ScriptedArm]:
    reg, arm = Registers(), ScriptedArm()
    return ControlScript(program, arm, reg, log=lambda _m: None), reg, arm  # type: ignore[arg-type]


def test_handshake_of_a_blocking_command_then_clear() -> None:
    s, reg, arm = _script()
    assert reg.out_int[0] == READY
    reg.in_int[0] = 8  # zeroFtSensor
    s.step()
    assert reg.out_int[0] == DONE and arm.calls == [("zero_ft",)]
    s.step()  # the command register still holds 8: executed once only
    assert arm.calls == [("zero_ft",)] and reg.out_int[0] == DONE
    reg.in_int[0] = 0  # ur_rtde's sendClearCommand
    s.step()
    assert reg.out_int[0] == READY and s.running


def test_servol_is_real_time_and_unknown_commands_stop_the_script() -> None:
    s, reg, arm = _script()
    reg.in_int[0] = 24
    reg.in_double[:11] = [0.1, 0.2, 0.3, math.pi, 0.0, 0.0, 0.0, 0.0, 0.002, 0.05, 500.0]
    s.step()
    s.step()
    assert reg.out_int[0] == READY  # never "done": the client does not wait for a servo command
    assert arm.calls[0] == ("servo_l", (0.1, 0.2, 0.3, math.pi, 0.0, 0.0), 0.05, 500.0) and len(arm.calls) == 2
    reg.in_int[0] = 0
    s.step()
    reg.in_int[0] = 1  # moveJ: not emulated
    s.step()
    assert not s.running
    s2, reg2, _ = _script()
    reg2.in_int[0] = 255  # stopScript
    s2.step()
    assert not s2.running and reg2.out_int[0] == READY  # no "done" for stopScript


def test_upper_range_registers_offset() -> None:
    assert register_offset("    global reg_offset_int = 24\n") == 24
    s, reg, arm = _script("rtde_cmd() signal_ready() global reg_offset_int = 24")
    assert reg.out_int[24] == READY and reg.out_int[0] == 0
    reg.in_int[24] = 18  # teachMode
    s.step()
    assert arm.calls == [("teach", True)] and reg.out_int[24] == DONE


def test_only_loopback_addresses() -> None:
    check_host("127.0.0.9")
    check_host("127.23.1.2")
    for bad in ("0.0.0.0", "192.168.1.10", "10.0.0.1", "127.1", "example.org"):
        with pytest.raises(ConfigError, match="loopback"):
            check_host(bad)


def test_tick_statistics() -> None:
    st = tick_statistics([0.0, 0.002, 0.004, 0.007, 0.009])
    assert st["median_ms"] == pytest.approx(2.0) and st["max_ms"] == pytest.approx(3.0)


# --------------------------------------------------------------------------- the emulated arm (physics)
@pytest.fixture(scope="module")
def cfg() -> Config:
    return load_config(CONFIG)


def test_servo_set_point_is_a_first_order_lag_of_one_over_gain(cfg: Config) -> None:
    from insertkit.emulation.ur_arm import SERVO_PERIOD_S, EmulatedUrArm

    arm = EmulatedUrArm(cfg)
    p0 = np.array(arm.tcp_pose_ur())
    target = p0.copy()
    target[2] += 0.002
    gain, n = 300.0, 5
    for _ in range(n):
        arm.servo_l(target, 0.03, gain)
        arm.tick()
    frac = (np.array(arm.target_pose_ur())[2] - p0[2]) / 0.002
    assert frac == pytest.approx(1 - math.exp(-n * SERVO_PERIOD_S * gain), rel=1e-6)
    for _ in range(200):
        arm.servo_l(target, 0.03, gain)
        arm.tick()
    assert np.array(arm.tcp_pose_ur())[2] == pytest.approx(target[2], abs=2e-5)  # the stiff servo arrives


def test_zero_ft_sensor_and_the_pose_dependent_offset(cfg: Config) -> None:
    from insertkit.emulation.ur_arm import EmulatedUrArm

    c = cfg.with_updates(ur_emulator={"ft_noise_force_n": 0.0, "ft_noise_torque_nm": 0.0, "ft_drift_n_per_sqrt_s": 0.0,
                                      "ft_drift_nm_per_sqrt_s": 0.0})  # fmt: skip
    arm = EmulatedUrArm(c)
    arm.tick()
    f0 = arm.tcp_force()
    assert 0.1 < np.linalg.norm(f0[:3]) <= math.sqrt(3) * c.ur_emulator.ft_offset_force_n  # an offset of a few N
    arm.zero_ft()
    arm.tick()
    assert np.abs(arm.tcp_force()).max() < 1e-6  # zeroed at this pose


def test_contact_above_the_force_limit_is_a_protective_stop(cfg: Config) -> None:
    from insertkit.emulation.ur_arm import EmulatedUrArm

    arm = EmulatedUrArm(cfg.with_updates(ur_emulator={"force_limit_n": 3.0}))
    pose = np.array(arm.tcp_pose_ur())
    for k in range(600):  # 4 mm off the hole centre (on the rim), then down to 2 mm below the plate top
        target = pose.copy()
        target[0] += 0.004
        target[2] = pose[2] + (-0.002 - pose[2]) * min(1.0, k / 400)
        arm.servo_l(target, 0.03, 300.0)
        arm.tick()
        if arm.protective_stop:
            break
    assert arm.protective_stop and "force limit" in arm.stop_reason
    z = arm.tcp_pose_ur()[2]
    arm.servo_l(np.array(arm.tcp_pose_ur()) - [0, 0, 0.001, 0, 0, 0], 0.03, 300.0)  # ignored while stopped
    for _ in range(20):
        arm.tick()
    assert arm.tcp_pose_ur()[2] == pytest.approx(z, abs=2e-4)


def test_teach_mode_holds_still_and_follows_the_hand(cfg: Config) -> None:
    from insertkit.emulation.ur_arm import SERVO_PERIOD_S, EmulatedUrArm

    arm = EmulatedUrArm(cfg)
    arm.set_teach(True)
    p0 = np.array(arm.tcp_pose_ur()[:3])
    for _ in range(100):
        arm.tick()
    assert np.linalg.norm(np.array(arm.tcp_pose_ur()[:3]) - p0) < 2e-5  # no hand force: still
    arm.set_hand_force([2.0, 0.0, 0.0])
    n = 250
    for _ in range(n):
        arm.tick()
    moved = arm.tcp_pose_ur()[0] - p0[0]
    assert moved == pytest.approx(2.0 / cfg.ur_emulator.teach_damping_n_s_per_m * n * SERVO_PERIOD_S, rel=0.1)


def test_effective_mass_in_the_config_is_the_arms(cfg: Config) -> None:
    # configs/ur_emulator.toml's robot.mass_kg: the arm's operational-space inertia along z at the plate
    import mujoco

    from insertkit.emulation.ur_arm import EmulatedUrArm

    sim = EmulatedUrArm(cfg).sim
    m, d = sim.model, sim.data
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jp, jr, d.xpos[sim._peg], sim._peg)
    j = np.vstack([jp, jr])
    minv_jt = np.zeros((6, m.nv))
    mujoco.mj_solveM(m, d, minv_jt, j)
    lam_zz = np.linalg.inv(minv_jt @ j.T)[2, 2]
    assert cfg.robot.mass_kg == pytest.approx(lam_zz, rel=0.05)


# --------------------------------------------------------------------------- the real client (ur_rtde) over TCP
needs_ur_rtde = pytest.mark.skipif(
    not all(__import__("importlib").util.find_spec(m) for m in ("rtde_control", "rtde_receive")),
    reason="the [ur] extra (ur_rtde) is not installed",
)


class Emulator:
    """``insertkit ur-emulator`` in its own process on ``host``, bounded by ``--duration``."""

    def __init__(self, host: str, config: Path, log: Path, duration_s: float = 300.0, extra: tuple[str, ...] = ()) -> None:
        self.host, self.log = host, log
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "insertkit", "ur-emulator", "--host", host, "--config", str(config),
             "--duration", str(duration_s), *extra],
            stdout=subprocess.DEVNULL, stderr=log.open("w"),
        )  # fmt: skip
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"the emulator exited: {log.read_text()}")
            try:
                socket.create_connection((host, 30004), timeout=0.5).close()
                return
            except OSError:
                time.sleep(0.2)
        raise AssertionError("the emulator did not open its RTDE port in 60 s")

    def count(self, text: str) -> int:
        return self.log.read_text().count(text)

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(timeout=10)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.kill()


def _client_config(tmp_path: Path, host: str, *, drift: bool = True) -> Path:
    text = CONFIG.read_text().replace('host = "127.0.0.1"', f'host = "{host}"')
    if not drift:  # the sensor's random walk grows with the wall time between tare and reading (a loaded machine)
        text += "\n[ur_emulator]\nft_drift_n_per_sqrt_s = 0.0\nft_drift_nm_per_sqrt_s = 0.0\n"
    path = tmp_path / "ur.toml"
    path.write_text(text)
    return path


def _insertkit(*args: str, timeout_s: float = 300.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "insertkit", *args], capture_output=True, text=True, timeout=timeout_s)


@needs_ur_rtde
def test_real_client_handshake_at_the_wire(tmp_path: Path) -> None:
    # RTDE by hand: protocol version 2 accepted, controller version 5.15, an output recipe, one data package
    host = "127.23.0.1"
    emu = Emulator(host, _client_config(tmp_path, host), tmp_path / "emu.log", duration_s=60)
    try:
        s = socket.create_connection((host, 30004), timeout=5)
        s.sendall(wire.pack_message(wire.REQUEST_PROTOCOL_VERSION, struct.pack(">H", 2)))
        assert s.recv(4) == wire.pack_message(wire.REQUEST_PROTOCOL_VERSION, b"\x01")
        s.sendall(wire.pack_message(wire.GET_URCONTROL_VERSION))
        assert struct.unpack(">HB4I", s.recv(19))[2:4] == (5, 15)
        s.sendall(wire.pack_message(wire.SETUP_OUTPUTS, struct.pack(">d", 125.0) + b"timestamp,actual_TCP_force"))
        head = s.recv(3)
        body = s.recv(wire.HEADER.unpack(head)[0] - 3)
        assert body[0] == 1 and body[1:] == b"DOUBLE,VECTOR6D"
        s.sendall(wire.pack_message(wire.START))
        assert s.recv(4)[3] == 1
        head = s.recv(3)
        size, cmd = wire.HEADER.unpack(head)
        assert cmd == wire.DATA_PACKAGE and size == 3 + 1 + 8 + 48
        s.close()
    finally:
        emu.stop()


@needs_ur_rtde
def test_probe_through_the_real_client(tmp_path: Path) -> None:
    from insertkit.sim import crescent_reference_moment

    host = "127.23.0.2"
    cfg_path = _client_config(tmp_path, host, drift=False)
    emu = Emulator(host, cfg_path, tmp_path / "emu.log")
    try:
        out = tmp_path / "p.json"
        r = _insertkit("probe", "--dx", "4", "--config", str(cfg_path), "--json", str(out))
        assert r.returncode == 0, r.stderr[-2000:]
        doc = json.loads(out.read_text())
        assert doc["settled"], doc["reason"]
        w = np.asarray(doc["steady_wrench"])
        # eq. (1) through ur_rtde and the stiff servo (the 5 % target is measured in benchmarks/bench_ur_emulator.py
        # on a quiet machine; a test on a loaded one allows 10 %)
        assert w[2] == pytest.approx(doc["predicted_force_n"], rel=0.10)
        g = load_config(cfg_path).geometry
        d = np.asarray(doc["final_tip_position_m"][:2]) - np.asarray(g.hole_xy_m)
        ref = crescent_reference_moment(d, g.peg_radius_m, g.hole_radius_m, w[2])
        # the rim moment (target 15 %: the benchmark); the emulated sensor's pose-dependent torque offset
        # (0.3 N*m amplitude, the datasheet's accuracy) moves by a few mN*m between the tare and the contact
        assert np.linalg.norm(w[3:5] - ref[:2]) < 0.25 * np.linalg.norm(ref[:2])
        assert emu.count("RTDE Control Script Loaded") >= 1 and emu.count("Received stop script!") >= 1
    finally:
        emu.stop()


@pytest.mark.slow
@needs_ur_rtde
def test_evaluate_error_added_through_the_real_client(tmp_path: Path, pipeline) -> None:  # noqa: ANN001
    # an error-added trial end to end through ur_rtde: the trial's set-up (supervised moves, a tare),
    # the DMP's approach, spiral search in contact and the retract, every tick over RTDE
    host = "127.23.0.5"
    cfg_path = _client_config(tmp_path, host)
    emu = Emulator(host, cfg_path, tmp_path / "emu.log")
    try:
        out = tmp_path / "e.json"
        r = _insertkit("evaluate", "--skill", str(pipeline.skill_path), "--controller", "spiral", "--protocol",
                       "error-added", "--trials", "1", "--seed", "2", "--workers", "0", "--config", str(cfg_path),
                       "--json", str(out))  # fmt: skip
        assert r.returncode == 0, r.stderr[-2000:]
        doc = json.loads(out.read_text())
        assert doc["trials"] == 1 and doc["successes"] == 1, doc["reasons"]
        assert doc["max_force_n"] < load_config(cfg_path).safety.force_limit_n
        assert emu.count("RTDE Control Script Loaded") >= 1 and emu.count("Received stop script!") >= 1
    finally:
        emu.stop()


@pytest.mark.slow
@needs_ur_rtde
def test_collection_survives_the_emulator_killed_and_resumes(tmp_path: Path) -> None:
    from insertkit.learning.dataset import read_steady

    host = "127.23.0.3"
    cfg_path = _client_config(tmp_path, host)
    data = tmp_path / "d.h5"
    # two trials: the first finishes, the emulator dies during the second, the rerun adds only the second
    args = ["collect", "--out", str(data), "--trials", "2", "--workers", "0", "--seed", "3", "--no-progress",
            "--config", str(cfg_path)]  # fmt: skip
    emu = Emulator(host, cfg_path, tmp_path / "emu1.log")
    # faulthandler: a client that hangs after the kill is dumped (SIGABRT) so the failure shows where
    proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "insertkit", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 240
        while emu.count("RTDE Control Script Loaded") < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)  # trial 0 done, trial 1 connected: kill the "robot" in the middle of trial 1
        assert proc.poll() is None, proc.communicate()
        emu.kill()
        t_kill = time.monotonic()
        try:
            _out, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)
            raise AssertionError("the client hung after the kill:\n" + proc.communicate()[1][-16000:]) from None
        waited = time.monotonic() - t_kill
    finally:
        if proc.poll() is None:
            proc.kill()
        emu.stop()
    # a crash's faulthandler dump ends with a long list of extension modules: show the stacks before it
    assert proc.returncode == 2, err.split("\nExtension modules:")[0][-6000:]
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("insertkit:")]
    assert len(lines) == 1 and host in lines[0], err[-2000:]
    assert waited < 15.0
    first = read_steady(data)
    assert len(first) >= 1
    emu2 = Emulator(host, cfg_path, tmp_path / "emu2.log")
    try:
        r = _insertkit(*args)
    finally:
        emu2.stop()
    assert r.returncode == 0, r.stderr[-2000:]
    got = read_steady(data)
    # a descent end, or the supervisor's stop below the hard limit (on a loaded machine a stale RTDE packet
    # can let the force overshoot: the trial stops with its reason, never at or over 30 N)
    assert len(got) == 2 and set(got.reason) <= {"steady", "inserted", "force_limit"}, got.reason
    assert np.all(got.max_force_n < load_config(cfg_path).safety.force_limit_n)
    assert list(got.index) == [0, 1]
    n = len(first)
    np.testing.assert_array_equal(got.wrench[:n], first.wrench)  # nothing lost, nothing rewritten


@needs_ur_rtde
def test_teach_mode_through_the_real_client(tmp_path: Path) -> None:
    # teachMode / endTeachMode (hand guiding) through ur_rtde: still without a hand, moving with one
    host = "127.23.0.4"
    emu = Emulator(host, _client_config(tmp_path, host), tmp_path / "emu.log", duration_s=120)
    code = f"""
import socket, sys, time
import rtde_control, rtde_receive
r = rtde_receive.RTDEReceiveInterface("{host}", 500.0)
c = rtde_control.RTDEControlInterface("{host}", 500.0)
p0 = r.getActualTCPPose()
assert c.teachMode()
time.sleep(0.5)
p1 = r.getActualTCPPose()
d = socket.create_connection(("{host}", 29999), timeout=5)
f = d.makefile("rw")
f.readline()
f.write("emulator hand force 4 0 0\\n"); f.flush(); f.readline()
t1, deadline = r.getTimestamp(), time.monotonic() + 30
while r.getTimestamp() - t1 < 0.5 and time.monotonic() < deadline:
    time.sleep(0.01)  # 0.5 s of the controller's clock, however slowly a loaded machine runs it
p2, dt = r.getActualTCPPose(), r.getTimestamp() - t1
f.write("emulator hand force 0 0 0\\n"); f.flush(); f.readline()
assert c.endTeachMode()
c.stopScript(); c.disconnect(); r.disconnect()
print(p1[0] - p0[0], p2[0] - p1[0], dt)
"""
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    finally:
        emu.stop()
    assert out.returncode == 0, out.stderr[-2000:]
    still, moved, dt = (float(v) for v in out.stdout.split())
    assert abs(still) < 1e-4
    # 4 N at 200 N*s/m: 20 mm/s, less the start from rest, over dt of the controller's own clock
    assert dt >= 0.5 and 0.008 < moved / dt < 0.03, (moved, dt)
