"""Demonstrations: validation, CSV files, and the scripted joystick teacher."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import ArrayLike

from insertkit.config import Config
from insertkit.errors import DataError
from insertkit.learning.demonstration import (
    MIN_SAMPLES,
    Demonstration,
    load_demonstrations,
    scripted_demonstration,
    teacher_plan,
)
from insertkit.robot import Robot, RobotState


class TrackingRobot(Robot):
    """A test Robot whose TCP follows the command through a critically damped
    second-order lag (omega rad/s; None: perfect tracking, measured = command)."""

    def __init__(self, start: ArrayLike, omega: float | None = None, period: float = 1 / 280) -> None:
        self._p = np.array(start, dtype=float)
        self._v = np.zeros(3)
        self._cmd = self._p.copy()
        self._t = 0.0
        self._seq = 0
        self._period = period
        self.omega = omega
        self.commands: list[np.ndarray] = []
        self.measured: list[np.ndarray] = []

    @property
    def control_period_s(self) -> float:
        return self._period

    def read(self) -> RobotState:
        return RobotState(
            time_s=self._t, seq=self._seq, position=self._p.copy(), orientation=np.array([1.0, 0, 0, 0]),
            wrench=np.zeros(6), commanded_position=self._cmd.copy(),
        )

    def command(self, position: ArrayLike, orientation: ArrayLike | None = None) -> None:
        self._cmd = np.array(position, dtype=float)
        if self.omega is None:
            self._p = self._cmd.copy()
        else:
            h = self._period / 8
            for _ in range(8):
                acc = self.omega**2 * (self._cmd - self._p) - 2 * self.omega * self._v
                self._v += h * acc
                self._p += h * self._v
        self._t += self._period
        self._seq += 1
        self.commands.append(self._cmd.copy())
        self.measured.append(self._p.copy())

    def tare(self) -> None:
        pass

    def stop(self) -> None:
        pass


def make_demo(config: Config | None = None, *, seed: int = 0, omega: float | None = 44.7) -> Demonstration:
    """A scripted demonstration on a TrackingRobot with the sim's z bandwidth (2 N/mm, 1 kg)."""
    cfg = config or Config()
    return scripted_demonstration(TrackingRobot(cfg.demo.start_position_m, omega=omega), cfg, seed=seed)


# ---------------------------------------------------------------------- Demonstration
def _line(n: int = 10) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, n)
    return t, np.column_stack([t, 2 * t, -t])


def test_valid_demonstration_properties_and_frozen_arrays() -> None:
    t, p = _line()
    d = Demonstration(t + 5.0, p)
    assert d.n_samples == 10 and d.duration_s == pytest.approx(1.0)
    np.testing.assert_allclose(d.start, [0, 0, 0])
    np.testing.assert_allclose(d.goal, [1, 2, -1])
    np.testing.assert_allclose(d.normalised_time(), t)
    np.testing.assert_allclose(d.velocities(), np.tile([1.0, 2.0, -1.0], (10, 1)), atol=1e-12)
    with pytest.raises(ValueError):
        d.positions[0, 0] = 1.0  # the arrays are read-only
    p[0, 0] = 99.0  # and copied, so the caller's array does not reach in
    assert d.positions[0, 0] == 0.0


@pytest.mark.parametrize(
    ("t", "p", "match"),
    [
        (np.linspace(0, 1, 10), np.zeros((10, 2)), r"shape \(N, 3\)"),
        (np.linspace(0, 1, 10), np.zeros((9, 3)), "10 samples but positions has 9"),
        (np.zeros((10, 1)), np.zeros((10, 3)), r"shape \(N,\)"),
        (np.linspace(0, 1, MIN_SAMPLES - 1), np.zeros((MIN_SAMPLES - 1, 3)), "at least"),
        (np.r_[0, 1, 2, 2, 3, 4.0], np.zeros((6, 3)), "sample 3: time .* strictly increase"),
        (np.r_[0, 1, np.nan, 3, 4, 5.0], np.zeros((6, 3)), "sample 2: time is not finite"),
        (np.linspace(0, 1, 6), np.r_[np.zeros((4, 3)), [[0, np.inf, 0]], np.zeros((1, 3))], "sample 4, y"),
    ],
)
def test_invalid_demonstration_raises_data_error(t: np.ndarray, p: np.ndarray, match: str) -> None:
    with pytest.raises(DataError, match=match):
        Demonstration(t, p, source="here")


# ---------------------------------------------------------------------- CSV
def test_csv_round_trip_is_exact(tmp_path) -> None:
    d = make_demo(seed=3)
    path = tmp_path / "demo.csv"
    d.to_csv(path)
    assert path.read_text().splitlines()[0] == "t,x,y,z"
    back = Demonstration.from_csv(path)
    np.testing.assert_array_equal(back.t, d.t)
    np.testing.assert_array_equal(back.positions, d.positions)
    assert back.source == str(path)
    assert not (tmp_path / "demo.csv.tmp").exists()


def test_csv_columns_in_any_order_and_extra_columns_are_ignored(tmp_path) -> None:
    path = tmp_path / "log.csv"
    rows = "\n".join(f"{i},{0.1 * i},{i * 1e-3},{-i * 1e-3},{2 * i * 1e-3}" for i in range(6))
    path.write_text("\ufeffseq, t ,z,x,y\n" + rows + "\n\n")
    d = Demonstration.from_csv(path)
    np.testing.assert_allclose(d.t, 0.1 * np.arange(6))
    np.testing.assert_allclose(d.positions[:, 0], -1e-3 * np.arange(6))  # x came from the 4th column
    np.testing.assert_allclose(d.positions[:, 2], 1e-3 * np.arange(6))


GOOD_ROWS = ["0,0,0,0.1", "0.1,0.01,0,0.09", "0.2,0.02,0,0.08", "0.3,0.03,0,0.07", "0.4,0.04,0,0.06", "0.5,0.05,0,0.05"]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "is empty"),
        ("\n\n", "is empty"),
        ("t,x,y\n0,0,0\n", "missing column.* z"),
        ("time,x,y,z\n0,0,0,0\n", "missing column.* t"),
        ("t,x,y,z\n0,0,0,0.1\n", "1 data row"),
        ("t,x,y,z\n" + "\n".join(GOOD_ROWS[:3]) + "\n0.3,nan,0,0\n", "line 5, column x: 'nan' is not a finite number"),
        ("t,x,y,z\n" + "\n".join(GOOD_ROWS[:2]) + "\n0.2,0,inf,0\n", "line 4, column y: 'inf'"),
        ("t,x,y,z\n" + "\n".join(GOOD_ROWS[:2]) + "\n0.2,0,abc,0\n", r"line 4, column y: not a number \('abc'\)"),
        ("t,x,y,z\n" + "\n".join(GOOD_ROWS[:2]) + "\n0.2,0,0\n", "line 4: 3 field"),
        ("t,x,y,z\n" + "\n".join(GOOD_ROWS[:3]) + "\n0.15,0,0,0\n" + GOOD_ROWS[4], "line 5, column t: time 0.15 s .* strictly"),
        ("t,x,y,z\n" + "\n".join(GOOD_ROWS[:3]) + "\n0.2,0,0,0\n" + GOOD_ROWS[4], "line 5, column t"),
    ],
)
def test_bad_csv_gives_data_error_naming_file_line_and_column(tmp_path, text: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataError, match=match) as info:
        Demonstration.from_csv(path)
    assert str(path) in str(info.value)


def test_missing_file_and_directory(tmp_path) -> None:
    with pytest.raises(DataError, match="not found: .*nope.csv"):
        Demonstration.from_csv(tmp_path / "nope.csv")
    with pytest.raises(DataError, match="is a directory"):
        Demonstration.from_csv(tmp_path)
    with pytest.raises(DataError, match="no demonstration files"):
        load_demonstrations([])


def test_unwritable_csv_gives_data_error(tmp_path) -> None:
    t, p = _line()
    with pytest.raises(DataError, match="cannot write"):
        Demonstration(t, p).to_csv(tmp_path / "no_such_dir" / "d.csv")


# ---------------------------------------------------------------------- teacher
def _phases(cfg: Config, d: Demonstration) -> dict[str, np.ndarray]:
    speed = np.linalg.norm(d.velocities(), axis=1)
    hx, hy = cfg.geometry.hole_xy_m
    at_hover = np.linalg.norm(d.positions - [hx, hy, cfg.demo.hover_height_m], axis=1) < 1e-9
    return {"speed": speed, "pause": at_hover}


def test_teacher_goes_from_start_via_a_pause_above_the_hole_into_it() -> None:
    cfg = Config()
    d = make_demo(cfg, seed=0, omega=None)
    np.testing.assert_allclose(d.start, cfg.demo.start_position_m, atol=1e-12)
    hx, hy = cfg.geometry.hole_xy_m
    np.testing.assert_allclose(d.goal, [hx, hy, -cfg.demo.insert_depth_m], atol=1e-9)
    ph = _phases(cfg, d)
    pause_s = ph["pause"].sum() * (1 / 280)
    jitter = 0.25 * cfg.demo.speed_unevenness
    assert cfg.demo.pause_s * (1 - jitter) - 0.02 <= pause_s <= cfg.demo.pause_s * (1 + jitter) + 0.02
    # the pause is one interval between the approach and the descent
    idx = np.flatnonzero(ph["pause"])
    assert np.all(np.diff(idx) == 1)
    assert d.positions[: idx[0], 2].min() >= cfg.demo.hover_height_m - 1e-9  # approach stays above hover height
    after = d.positions[idx[-1] :]
    np.testing.assert_allclose(after[:, :2], np.tile([hx, hy], (len(after), 1)), atol=1e-9)  # straight down
    assert np.all(np.diff(after[:, 2]) <= 1e-12)  # monotonic descent
    # ends at rest for the final hold
    n_hold = int(round(cfg.demo.final_hold_s * 280))
    assert ph["speed"][-n_hold:].max() < 1e-9
    # mean speeds near the configured ones
    t_approach = d.t[idx[0]]
    dist = np.linalg.norm(np.subtract([hx, hy, cfg.demo.hover_height_m], cfg.demo.start_position_m))
    assert dist / t_approach == pytest.approx(cfg.demo.approach_speed_m_s, rel=0.1)


def test_teacher_speed_is_uneven_but_smooth_and_reproducible() -> None:
    cfg = Config()
    even = cfg.with_updates(demo={"speed_unevenness": 0.0, "path_bow_m": 0.0})
    plan0 = teacher_plan(even, cfg.demo.start_position_m, seed=0, dt=1 / 280)
    plan1 = teacher_plan(cfg, cfg.demo.start_position_m, seed=0, dt=1 / 280)
    plan2 = teacher_plan(cfg, cfg.demo.start_position_m, seed=1, dt=1 / 280)
    np.testing.assert_array_equal(plan1, teacher_plan(cfg, cfg.demo.start_position_m, seed=0, dt=1 / 280))
    assert plan1.shape != plan2.shape or np.abs(plan1 - plan2).max() > 1e-4

    def approach_speed(plan: np.ndarray) -> np.ndarray:
        v = np.linalg.norm(np.diff(plan, axis=0), axis=1) * 280
        end = int(np.argmax(v < 1e-9))  # first tick of the pause
        return v[:end]

    s0, s1 = approach_speed(plan0), approach_speed(plan1)
    # minimum jerk without unevenness is a symmetric bell; the teacher's is not
    assert np.abs(s0 - s0[::-1]).max() < 0.02 * s0.max()
    assert np.abs(s1 - s1[::-1]).max() > 0.05 * s1.max()
    # ... yet smooth: no jumps in speed from one tick to the next
    assert np.abs(np.diff(s1)).max() < 0.01 * s1.max()
    # the bow takes the path off the straight line, by at most path_bow_m
    start, hover = plan1[0], plan1[len(s1)]
    u = (hover - start) / np.linalg.norm(hover - start)
    rel = plan1[: len(s1)] - start
    off = np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max()
    assert 0 < off <= cfg.demo.path_bow_m + 1e-12


def test_teacher_records_measured_positions_not_commands() -> None:
    cfg = Config()
    robot = TrackingRobot(cfg.demo.start_position_m, omega=30.0)
    d = scripted_demonstration(robot, cfg, seed=2)
    assert d.n_samples == len(robot.commands) + 1  # one command per tick, plus the first reading
    np.testing.assert_array_equal(d.positions[1:], np.asarray(robot.measured))
    lag = np.abs(d.positions[1:] - np.asarray(robot.commands)).max()
    assert lag > 1e-3  # a lagging robot: the measured path is not the commanded one
    np.testing.assert_allclose(np.diff(d.t), 1 / 280)
    assert d.t[0] == 0.0


def test_teacher_first_brings_a_far_robot_to_the_start_unrecorded() -> None:
    cfg = Config()
    robot = TrackingRobot([0.0, 0.0, 0.15], omega=None)
    d = scripted_demonstration(robot, cfg, seed=0)
    np.testing.assert_allclose(d.start, cfg.demo.start_position_m, atol=1e-12)
    assert len(robot.commands) > d.n_samples - 1  # the pre-move was commanded but not recorded


def test_teacher_honours_hole_position_and_depth() -> None:
    cfg = Config().with_updates(geometry={"hole_xy_m": (0.03, 0.02)}, demo={"insert_depth_m": 0.012, "pause_s": 0.0})
    d = make_demo(cfg, seed=5, omega=None)
    np.testing.assert_allclose(d.goal, [0.03, 0.02, -0.012], atol=1e-9)


@pytest.mark.parametrize(
    "updates",
    [{}, {"geometry": {"hole_xy_m": (0.03, 0.02)}, "demo": {"start_position_m": (0.03, 0.02, 0.05)}}],
    ids=["default", "moved-hole-start-above-it"],
)
def test_teacher_on_the_simulated_robot_puts_the_peg_in_the_hole(updates: dict) -> None:
    from insertkit.sim import MujocoRobot

    cfg = Config().with_updates(**updates)
    robot = MujocoRobot(cfg, seed=0)
    robot.reset(list(cfg.demo.start_position_m))
    d = scripted_demonstration(robot, cfg, seed=0)
    robot.close()
    hx, hy = cfg.geometry.hole_xy_m
    assert np.linalg.norm(d.start - cfg.demo.start_position_m) < 1e-3
    # in the hole: the tip is below the surface, within the clearance of the axis
    assert d.goal[2] < -cfg.demo.insert_depth_m + 1e-3
    assert np.linalg.norm(d.goal[:2] - [hx, hy]) < cfg.geometry.clearance_m
    assert np.linalg.norm(d.velocities()[-1]) < 1e-3  # and at rest
