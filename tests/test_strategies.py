"""The correction strategies' rules on synthetic predictions, and their registry."""

import math

import numpy as np
import pytest

from insertkit.config import Config
from insertkit.control.insertion.strategies import (
    STRATEGIES,
    CorrectionStrategy,
    Prediction,
    RegressionStep,
    SignStep,
    make_strategy,
)
from insertkit.errors import ConfigError


def pred(d, p, std=(1e-3, 1e-3)):
    return Prediction(np.asarray(d, float), np.asarray(std, float), np.asarray(p, float))


def test_sign_steps_against_the_predicted_sign():
    s = SignStep(Config())
    step = s.next_step(pred([0.004, -0.003], [0.9, 0.2]), [])
    np.testing.assert_array_equal(step, [-0.002, 0.002])


def test_sign_step_halves_on_a_flip_per_axis_down_to_the_minimum():
    cfg = Config()
    s = SignStep(cfg)
    # x flips every attempt, y never does.
    seq = [[0.9, 0.9], [0.1, 0.9], [0.9, 0.9], [0.1, 0.9], [0.9, 0.9]]
    steps = np.array([s.next_step(pred([0, 0], p), []) for p in seq])
    np.testing.assert_allclose(np.abs(steps[:, 0]), [0.002, 0.001, 0.0005, 0.0005, 0.0005])  # floor: min_step_m
    np.testing.assert_allclose(steps[:, 1], [-0.002] * 5)
    np.testing.assert_array_equal(np.sign(steps[:, 0]), [-1, 1, -1, 1, -1])


def test_reset_forgets_the_previous_insertion():
    s = SignStep(Config())
    s.next_step(pred([0, 0], [0.9, 0.9]), [])
    s.next_step(pred([0, 0], [0.1, 0.1]), [])
    s.reset()
    np.testing.assert_array_equal(np.abs(s.next_step(pred([0, 0], [0.1, 0.1]), [])), [0.002, 0.002])


def test_regression_moves_by_the_mean_where_confident():
    cfg = Config()
    s = RegressionStep(cfg)
    # confident on both axes (|p - 1/2| >= 0.3): the step is -d_mean
    step = s.next_step(pred([0.0037, -0.0012], [0.95, 0.05]), [])
    np.testing.assert_allclose(step, [-0.0037, 0.0012])


def test_regression_clips_the_mean_and_falls_back_to_sign_steps():
    cfg = Config()
    r_max = 2 * cfg.geometry.peg_radius_m
    s = RegressionStep(cfg)
    # x: confident, far: clipped to 2R; y: not confident (|0.6 - 0.5| < 0.3): sign step
    step = s.next_step(pred([0.05, 0.004], [0.95, 0.6]), [])
    np.testing.assert_allclose(step, [-r_max, -cfg.insertion.step_m])
    # x: confident, tiny mean: at least min_step_m
    step = RegressionStep(cfg).next_step(pred([1e-6, 0.0], [0.95, 0.95]), [])
    assert step[0] == pytest.approx(-cfg.insertion.min_step_m)


def test_regression_stops_trusting_the_mean_after_a_flip():
    cfg = Config()
    s = RegressionStep(cfg)
    s.next_step(pred([0.003, 0.003], [0.95, 0.95]), [])
    # x flips: the step halves and x falls back to the sign step; y keeps the mean
    step = s.next_step(pred([-0.003, 0.0025], [0.05, 0.95]), [])
    np.testing.assert_allclose(step, [0.001, -0.0025])


def test_prediction_from_model_output_and_sign():
    p = Prediction.from_model_output(([[0.001], [-0.002]], [0.1, 0.2], [0.5, 0.49]))
    np.testing.assert_array_equal(p.d_mean_m, [0.001, -0.002])
    np.testing.assert_array_equal(p.sign, [1.0, -1.0])  # P = 1/2 counts as positive


def test_registry_is_chosen_from_config():
    assert set(STRATEGIES) == {"sign", "regression", "oneshot"}
    for name, cls in STRATEGIES.items():
        assert cls.name == name and issubclass(cls, CorrectionStrategy)
        cfg = Config().with_updates(insertion={"strategy": name})
        assert type(make_strategy(cfg)) is cls
    assert type(make_strategy(Config(), "regression")) is RegressionStep


def test_unknown_strategy_is_a_config_error_naming_the_allowed_values():
    with pytest.raises(ConfigError, match="sign, regression"):
        make_strategy(Config(), "oneshot-typo")


def test_the_base_is_abstract():
    with pytest.raises(TypeError):
        CorrectionStrategy(Config())  # type: ignore[abstract]


def test_a_reading_that_disagrees_with_the_last_step_is_inconsistent():
    """d_k = d_(k-1) + step within the combined calibrated intervals; unchecked beyond R or without intervals."""
    from insertkit.control.insertion.attempt import AttemptLog
    from insertkit.control.insertion.strategies.base import consistent_with_last_step
    from insertkit.reasons import Reason

    read = Prediction(
        np.array([0.004, -0.001]), np.full(2, 1e-4), np.array([0.9, 0.1]), familiarity=0.5, interval95_m=np.full(2, 3e-4)
    )
    prev = AttemptLog(1, [0.0, 0.0], Reason.STEADY, False, 9.0, 1.0, prediction=read, step_m=[-0.002, 0.002])
    now = AttemptLog(2, [-0.002, 0.002], Reason.STEADY, False, 9.0, 1.0)
    pred = Prediction(np.array([0.0021, 0.0009]), np.full(2, 1e-4), np.array([0.9, 0.8]), interval95_m=np.full(2, 3e-4))
    assert consistent_with_last_step(pred, [prev, now], 0.01)  # expected (2, 1) mm, read (2.1, 0.9)
    wrong = Prediction(np.array([-0.003, 0.004]), np.full(2, 1e-4), np.array([0.1, 0.9]), interval95_m=np.full(2, 3e-4))
    assert not consistent_with_last_step(wrong, [prev, now], 0.01)
    assert consistent_with_last_step(wrong, [prev, now], 0.003)  # expected beyond R: nothing to check against
    far = Prediction(np.array([0.012, 0.003]), np.full(2, 1e-4), np.array([0.9, 0.9]), interval95_m=np.full(2, 3e-4))
    assert not consistent_with_last_step(far, [prev, now], 0.01)  # expected within R, read beyond it: judged
    # the square region holds a corner the disc does not: the previous reading (4, -1) mm, expected (2, 1) mm
    assert consistent_with_last_step(wrong, [prev, now], 0.0039)  # disc: |(4, -1)| = 4.1 mm > R
    assert not consistent_with_last_step(wrong, [prev, now], 0.004, "square")  # square: |4| <= 4 mm
    assert consistent_with_last_step(wrong, [now], 0.01)  # no previous reading


def test_a_hole_that_runs_away_a_step_at_a_time_is_inconsistent():
    """Each reading agrees with the last one and the step (its interval widening), yet the hole they
    imply runs away a step at a time: the first, precise reading shows it (d_1 + a_4 - a_1 = +1 mm,
    read -2 mm, against sqrt(0.4^2 + 2^2) = 2.04 mm), which the gross contradiction judges."""
    from insertkit.control.insertion.attempt import AttemptLog
    from insertkit.control.insertion.strategies.base import (
        consistent_with_last_step,
        contradicts_last_step,
        step_discrepancy,
    )
    from insertkit.reasons import Reason

    def reading(d_mm: float, half_mm: float) -> Prediction:
        return Prediction(
            np.array([d_mm * 1e-3, 0.0]),
            np.full(2, 1e-4),
            np.array([0.1, 0.5]),
            familiarity=0.5,
            interval95_m=np.full(2, half_mm * 1e-3),
        )

    logs = [AttemptLog(k + 1, [2e-3 * k, 0.0], Reason.STEADY, False, 9.0, 1.0, step_m=[2e-3, 0.0]) for k in range(4)]
    preds = [reading(-5.0, 0.4), reading(-2.5, 2.0), reading(-2.0, 2.0), reading(-2.0, 2.0)]
    for k in range(3):
        logs[k].prediction = preds[k]
    # the last step alone: d_3 + 2 mm = 0 mm, read -2 mm, within sqrt(2^2 + 2^2)
    assert consistent_with_last_step(preds[3], logs, 0.01)
    last = step_discrepancy(preds[3], logs, 0.01)
    assert last is not None and np.all(last[0] <= last[1])
    gap = step_discrepancy(preds[3], logs, 0.01, every=True)
    assert gap is not None
    np.testing.assert_allclose(gap[:, 0], [3e-3, math.hypot(0.4e-3, 2e-3)])  # the pair with the first reading
    assert contradicts_last_step(preds[3], logs, 0.01, factor=1.0, floor_m=1e-3)
    assert not contradicts_last_step(preds[3], logs, 0.01, factor=3.0, floor_m=1e-3)  # not grossly


def test_a_reading_that_puts_the_hole_beyond_the_cameras_error_is_inconsistent():
    """h = a_k - d_k against the first aim (the camera's estimate), within R per axis give or take
    the reading's half-width."""
    from insertkit.control.insertion.attempt import AttemptLog
    from insertkit.control.insertion.strategies.base import consistent_with_camera
    from insertkit.reasons import Reason

    first = AttemptLog(1, [0.0, 0.0], Reason.STEADY, False, 9.0, 1.0)
    there = AttemptLog(2, [0.012, 0.0], Reason.STEADY, False, 9.0, 1.0)
    near = AttemptLog(2, [0.008, 0.0], Reason.STEADY, False, 9.0, 1.0)
    pred = Prediction(np.array([-0.001, 0.0]), np.full(2, 1e-4), np.array([0.1, 0.5]), interval95_m=np.full(2, 5e-4))
    assert not consistent_with_camera(pred, [first, there], 0.010)  # the hole 13 mm out, 12.5 beyond doubt
    assert consistent_with_camera(pred, [first, near], 0.010)  # 9 mm
    assert consistent_with_camera(pred, [first, there], 0.013)  # a camera trusted less far
    no_interval = Prediction(np.array([-0.001, 0.0]), np.full(2, 1e-4), np.array([0.1, 0.5]))
    assert consistent_with_camera(no_interval, [first, there], 0.010)


def test_a_gross_contradiction_needs_both_the_factor_and_the_floor():
    from insertkit.control.insertion.attempt import AttemptLog
    from insertkit.control.insertion.strategies.base import contradicts_last_step, step_discrepancy
    from insertkit.reasons import Reason

    half = np.full(2, 3e-4)
    read = Prediction(np.array([0.004, -0.001]), np.full(2, 1e-4), np.array([0.9, 0.1]), familiarity=0.5, interval95_m=half)
    prev = AttemptLog(1, [0.0, 0.0], Reason.STEADY, False, 9.0, 1.0, prediction=read, step_m=[-0.002, 0.002])
    now = AttemptLog(2, [-0.002, 0.002], Reason.STEADY, False, 9.0, 1.0)
    wrong = Prediction(np.array([-0.003, 0.004]), np.full(2, 1e-4), np.array([0.1, 0.9]), interval95_m=half)
    gap = step_discrepancy(wrong, [prev, now], 0.01)
    assert gap is not None
    np.testing.assert_allclose(gap[0], [0.005, 0.003])  # expected (2, 1) mm, read (-3, 4)
    np.testing.assert_allclose(gap[1], np.hypot(half, half))
    assert contradicts_last_step(wrong, [prev, now], 0.01, factor=3.0, floor_m=0.002)
    assert not contradicts_last_step(wrong, [prev, now], 0.01, factor=3.0, floor_m=0.006)  # under the floor
    assert not contradicts_last_step(wrong, [prev, now], 0.01, factor=20.0, floor_m=0.002)  # within 20 half-widths
    assert not contradicts_last_step(wrong, [prev, now], 0.01, factor=0.0, floor_m=0.0)  # off
    assert not contradicts_last_step(wrong, [prev, now], 0.003, factor=3.0, floor_m=0.002)  # expected beyond R
