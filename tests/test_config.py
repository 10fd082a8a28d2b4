import tomllib

import pytest

from insertkit.config import Config, load_config, validate_config
from insertkit.errors import ConfigError


def test_defaults_are_the_papers():
    c = Config()
    assert c.robot.stiffness_n_per_mm == (10.0, 10.0, 2.0)
    assert c.robot.control_rate_hz == 280.0
    assert c.geometry.peg_diameter_m == 0.020 and c.geometry.hole_diameter_m == 0.022
    assert c.insertion.max_attempts == 10 and c.insertion.max_divergence_m == 0.015
    assert c.insertion.step_m == 0.002
    assert c.safety.force_limit_n == 30.0
    assert c.exploration_radius_m == pytest.approx(0.010)


def test_toml_round_trip(tmp_path):
    text = Config().to_toml()
    p = tmp_path / "c.toml"
    p.write_text(text)
    assert load_config(p) == Config()
    assert validate_config(tomllib.loads(text)) == Config()


@pytest.mark.parametrize(
    "toml,needle",
    [
        ("[geometry]\npeg_diameter_m = 0.03\n", "peg_diameter_m"),
        ("[accommodation]\ngamma = 1.2\n", "accommodation.gamma"),
        ("[accommodation]\ngain_m_per_n = 0\n", "accommodation.gain_m_per_n"),
        ("[robot]\nstiffness_n_per_mm = [10, -1, 2]\n", "robot.stiffness_n_per_mm"),
        ("[robot]\nbogus = 1\n", "unknown key"),
        ("[accommodation\n", "malformed TOML"),
        ("[accommodation]\ngamma = 'a'\n", "accommodation.gamma"),
    ],
)
def test_bad_config_names_the_field(tmp_path, toml, needle):
    p = tmp_path / "bad.toml"
    p.write_text(toml)
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert needle in str(e.value)
    assert "\n" not in str(e.value)


def test_missing_file():
    with pytest.raises(ConfigError, match="not found"):
        load_config("/nonexistent/x.toml")


def test_with_updates_validates():
    c = Config().with_updates(accommodation={"gamma": 0.7})
    assert c.accommodation.gamma == 0.7
    with pytest.raises(ConfigError):
        Config().with_updates(accommodation={"gamma": 7})
