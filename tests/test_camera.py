import numpy as np
import pytest

from insertkit.config import Config
from insertkit.evaluation.camera import Camera


def test_error_added_is_uniform_in_the_square():
    cam = Camera(Config(), "error-added")
    rng = np.random.default_rng(0)
    e = np.array([cam.error(rng) for _ in range(4000)])
    assert np.all(np.abs(e) <= 0.010)
    assert e.mean(axis=0) == pytest.approx([0, 0], abs=5e-4)
    assert e.std(axis=0) == pytest.approx([0.02 / np.sqrt(12)] * 2, rel=0.05)


def test_moving_hole_error_is_biased_and_bounded_by_R():
    cfg = Config()
    cam = Camera(cfg, "moving-hole")
    rng = np.random.default_rng(1)
    e = np.array([cam.error(rng) for _ in range(2000)])
    assert np.all(np.hypot(e[:, 0], e[:, 1]) <= cfg.geometry.peg_radius_m)
    th = np.deg2rad(cfg.camera.bias_direction_deg)
    assert e.mean(axis=0) == pytest.approx(cfg.camera.bias_m * np.array([np.cos(th), np.sin(th)]), abs=3e-4)


def test_estimate_adds_the_error():
    cam = Camera(Config(), "error-added")
    a = cam.estimate([0.1, 0.2], np.random.default_rng(3))
    b = np.array([0.1, 0.2]) + cam.error(np.random.default_rng(3))
    np.testing.assert_allclose(a, b)


def test_bad_protocol_and_bias():
    with pytest.raises(ValueError):
        Camera(Config(), "teleport")
    with pytest.raises(ValueError):
        Camera(Config().with_updates(camera={"bias_m": 0.02}), "moving-hole")
