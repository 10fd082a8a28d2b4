"""The mounting calibration: estimation against analytic samples, the routine against a known simulated mounting."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from insertkit.config import Config
from insertkit.control.calibration.routine import (
    CalibrationError,
    CalibrationSample,
    calibration_spot,
    estimate,
    run_calibration,
)
from insertkit.errors import ConfigError
from insertkit.robots import make_sim_robot


def _samples(p, angles_deg, gain, forces, noise=0.0, seed=0):
    """Readings of a sensor at ``p`` (peg frame) turned by ``angles_deg`` with ``gain``: w = g R^T [f; f x p]."""
    r = Rotation.from_euler("xyz", angles_deg, degrees=True).as_matrix()
    rng = np.random.default_rng(seed)
    out = []
    for f in forces:
        f = np.asarray(f, float)
        w = gain * np.concatenate([r.T @ f, r.T @ np.cross(f, p)])
        out.append(CalibrationSample(w + noise * rng.standard_normal(6), f))
    return out


FORCES = [(0, 0, 4), (0, 0, 8), (0, 0, 12), (2.4, 0, 8), (-2.4, 0, 8), (0, 2.4, 8), (0, -2.4, 8)]


def test_estimate_recovers_an_analytic_mounting_exactly():
    p = np.array([0.008, -0.006, 0.07])
    res = estimate(_samples(p, (4.0, -3.0, 90.0), 1.07, FORCES))
    np.testing.assert_allclose(res.sensor_offset_m, p, atol=1e-9)
    np.testing.assert_allclose(res.sensor_tilt_deg, (4.0, -3.0, 90.0), atol=1e-6)
    assert res.force_gain == pytest.approx(1.07, rel=1e-9)


def test_a_bias_common_to_every_sample_does_not_move_the_estimate():
    """What a tare over noisy readings leaves (sigma / sqrt(n) per channel) is in every sample alike:
    the estimate, centred on the samples' mean, is the same with it as without it."""
    p = np.array([0.008, -0.006, 0.07])
    clean = estimate(_samples(p, (4.0, -3.0, 90.0), 1.07, FORCES))
    bias = np.array([0.3, -0.2, 0.25, 0.004, -0.003, 0.002])
    biased = estimate([CalibrationSample(s.wrench + bias, s.force_n) for s in _samples(p, (4.0, -3.0, 90.0), 1.07, FORCES)])
    np.testing.assert_allclose(biased.sensor_offset_m, clean.sensor_offset_m, atol=1e-9)
    np.testing.assert_allclose(biased.sensor_tilt_deg, clean.sensor_tilt_deg, atol=1e-6)
    assert biased.force_gain == pytest.approx(clean.force_gain, rel=1e-9)


def test_standard_errors_cover_the_error_under_noise():
    p = np.array([0.005, 0.0, 0.06])
    errs = []
    for seed in range(20):
        res = estimate(_samples(p, (2.0, 1.0, 30.0), 0.95, FORCES, noise=0.02, seed=seed))
        errs.append(np.abs(res.sensor_offset_m[:2] - p[:2]) / res.sensor_offset_se_m[:2])
    assert np.median(np.concatenate(errs)) < 2.0  # the errors are of the size the standard errors say


def test_one_force_direction_cannot_fix_the_turn_about_it():
    with pytest.raises(CalibrationError, match="one way"):
        estimate(_samples(np.zeros(3), (0, 0, 10), 1.0, [(0, 0, 4), (0, 0, 8), (0, 0, 12), (0, 0, 6)]))


@pytest.mark.parametrize(
    "sensor",
    [
        {"lateral_offset_m": (0.010, -0.004), "force_gain": 1.08},
        {"tilt_deg": (5.0, -3.0, 90.0), "force_gain": 0.92},
    ],
)
def test_the_routine_recovers_a_simulated_mounting(sensor):
    """Targets: offsets within 0.3 mm (lateral), tilts within 0.3 deg, the gain within 1%; at most 60 s of robot time."""
    cfg = Config().with_updates(sensor=sensor)
    res = run_calibration(make_sim_robot(cfg, seed=3), cfg)
    s = cfg.sensor
    np.testing.assert_allclose(res.sensor_offset_m[:2], s.lateral_offset_m, atol=3e-4)
    tilt = list(s.tilt_deg) + [0.0] * (3 - len(s.tilt_deg))
    np.testing.assert_allclose(res.sensor_tilt_deg, tilt, atol=0.3)
    assert res.force_gain == pytest.approx(s.force_gain, rel=0.01)
    assert res.robot_time_s <= 60.0 and res.max_force_n < cfg.safety.soft_force_limit_n


def test_the_spot_is_on_the_plate_away_from_the_hole():
    cfg = Config()
    spot = calibration_spot(cfg)
    g = cfg.geometry
    assert np.hypot(*(spot - np.asarray(g.hole_xy_m))) - g.peg_radius_m > g.hole_diameter_m / 2
    assert abs(spot[0]) + g.peg_radius_m < g.plate_half_width_m
    with pytest.raises(ConfigError, match="no spot"):
        calibration_spot(cfg.with_updates(geometry={"plate_half_width_m": 0.03}))
