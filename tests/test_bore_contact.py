"""The two-point bore contact (insertkit.sim.contact.two_point_bore) against geometry and Whitney's quasi-static analysis.

Whitney, "Quasi-static assembly of compliantly supported rigid parts", J. Dyn. Sys. Meas. Control
104:65-77 (1982); the equations are in insertkit.sim.contact.whitney and docs/contact-model.md:

* chamfer crossing (45 degrees): F_z / F_x = (1 + mu) / (1 - mu), and with the lateral compliance
  K_x at the tip F_z grows by (1 + mu) / (1 - mu) K_x per metre of descent on the chamfer;
* one-point contact (the rim on the wall): F_z = mu F_x;
* the one- to two-point transition: l = (D - d cos theta) / sin theta (l theta = c D for small angles);
* two-point contact: the planar force and moment balance (insertkit.sim.contact.whitney.two_point_forces).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from insertkit.config import Config
from insertkit.errors import ConfigError
from insertkit.sim.contact.two_point_bore import BoreParams, TwoPointBore
from insertkit.sim.contact.whitney import chamfer_force_ratio, two_point_depth, two_point_forces, two_point_tilt
from insertkit.sim.mujoco_robot import MujocoRobot

D_PEG, D_HOLE = 0.008, 0.00804


def _config(*, mu: float = 0.3, chamfer: float = 0.0, k_rot: float = 2.0, tilt_y_deg: float = 0.0) -> Config:
    return Config.model_validate({
        "geometry": {"shape": "round", "peg_diameter_m": D_PEG, "hole_diameter_m": D_HOLE, "hole_chamfer_m": chamfer},
        "robot": {"rotational_stiffness_nm_per_rad": k_rot, "grasp_tilt_deg": [0.0, tilt_y_deg]},
        "sim": {"bore_contact": "two_point", "substeps": 8, "wall_segments": 48, "contact": {"friction": mu}},
        "sensor": {"noise_force_n": 0.0, "noise_torque_nm": 0.0},
    })


def _model(**kw: float) -> TwoPointBore:
    return TwoPointBore(BoreParams.from_config(_config(**kw)))


def _rot_y(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_refuses_what_it_does_not_model() -> None:
    base = _config()
    with pytest.raises(ConfigError, match="compliant wrist"):
        BoreParams.from_config(base.with_updates(robot={"rotational_stiffness_nm_per_rad": None, "grasp_tilt_deg": (0, 0)}))
    with pytest.raises(ConfigError, match="sharp peg"):
        BoreParams.from_config(base.with_updates(geometry={"peg_chamfer_m": 0.0002}))


def test_rim_on_the_wall_is_the_offset_past_the_clearance() -> None:
    m = _model()
    a, b = D_PEG / 2, D_HOLE / 2
    e = (b - a) + 3e-6  # 3 um past the clearance, untilted, 1 mm down the bore
    delta, kind, point, normal, rho = m.rim_contact((-e, 0.0, -1e-3), (1, 0, 0), (0, 1, 0), (0.0, 0.0))
    assert kind == "wall"
    assert delta == pytest.approx(3e-6, abs=1e-9)
    assert normal == pytest.approx((1.0, 0.0, 0.0))  # pushed back towards the axis
    assert point[0] == pytest.approx(-e - a)
    assert rho == pytest.approx(e + a)


@pytest.mark.parametrize("theta", [0.005, 0.02])
@pytest.mark.parametrize("azimuth", [0.0, 1.1])
def test_rim_and_edge_contacts_match_a_brute_force_search(theta: float, azimuth: float) -> None:
    """The closed-form candidates plus a Newton step find the deepest rim point and the edge point
    nearest the peg's axis (to 1 nm) for a tilted, offset peg, against 20000-point searches."""
    m = _model()
    a, b = D_PEG / 2, D_HOLE / 2
    rz = np.array([[math.cos(azimuth), -math.sin(azimuth), 0], [math.sin(azimuth), math.cos(azimuth), 0], [0, 0, 1]])
    rot = rz @ _rot_y(theta)
    u1, u2, n = rot[:, 0], rot[:, 1], rot[:, 2]
    tip = np.array([-(b - a) * 0.5, 4e-6, -2e-3])
    delta, _, _, _, _ = m.rim_contact(tuple(tip), tuple(u1), tuple(u2), (0.0, 0.0))
    phi = np.linspace(0, 2 * math.pi, 20000, endpoint=False)
    rim = tip + a * (np.cos(phi)[:, None] * u1 + np.sin(phi)[:, None] * u2)
    rho = np.hypot(rim[:, 0], rim[:, 1])
    assert delta == pytest.approx(max(0.0, float((rho - b).max())), abs=1e-9)
    d_edge, q, _ = m.edge_contact(tuple(tip), tuple(n), (0.0, 0.0))
    psi = np.linspace(0, 2 * math.pi, 20000, endpoint=False)
    pts = np.stack([b * np.cos(psi), b * np.sin(psi), np.zeros_like(psi)], axis=1) - tip
    s = pts @ n
    dist = np.linalg.norm(pts - s[:, None] * n, axis=1)
    assert d_edge == pytest.approx(max(0.0, float(a - dist.min())), abs=1e-9)


def test_friction_sticks_below_mu_fn_and_slides_at_it() -> None:
    """The bristle law: a peg pressed on the wall and creeping down it sticks (|f_t| < mu f_n,
    growing with the displacement), then slides at the Coulomb limit |f_t| = mu f_n."""
    mu = 0.3
    m = _model(mu=mu)
    a, b = D_PEG / 2, D_HOLE / 2
    m.engaged = True
    tip = [-(b - a) - 2e-6, 0.0, -1e-3]
    rot = np.eye(3).reshape(9)
    ratios = []
    for _ in range(400):
        tip[2] -= 1e-5 * m.params.timestep  # 10 um/s down the wall
        w = m.wrench(tuple(tip), rot, (0.0, 0.0, -1e-5), (0.0, 0.0, 0.0), (0.0, 0.0))
        assert w is not None
        # an untilted peg on the wall touches it along its side: the rim and the edge, one side
        assert {c.kind for c in m.last_contacts} == {"wall", "edge"}
        for c in m.last_contacts:
            assert c.normal[0] == pytest.approx(1.0)
            assert c.friction[2] > 0.0  # friction on the peg opposes its sliding down
        ratios.append(max(math.hypot(*c.friction) / c.normal_force for c in m.last_contacts))
    assert max(ratios) <= mu * (1 + 1e-9)
    assert ratios[5] < 0.5 * mu  # pre-sliding: sticking first
    assert ratios[-1] == pytest.approx(mu, rel=1e-6)  # then sliding at the Coulomb limit


def _descend(robot: MujocoRobot, x_c: float, z0: float, z_end: float, speed: float) -> list[tuple]:
    rows = []
    z = z0
    period = robot.control_period_s
    assert robot.bore is not None
    while z > z_end:
        z -= speed * period
        robot.command([x_c, 0.0, z])
        w = robot.true_contact_wrench()
        tip = robot.tip_position
        kinds = tuple(c.kind for c in robot.bore.model.last_contacts)
        pen = sum(c.penetration for c in robot.bore.model.last_contacts)
        rows.append((float(tip[0]), float(tip[2]), float(robot.data.qpos[4]), w, kinds, pen))
    return rows


@pytest.mark.parametrize("mu", [0.16, 0.47])
def test_chamfer_crossing_force_matches_whitney(mu: float) -> None:
    """The rim sliding down a 45-degree hole chamfer: F_z / F_x = (1 + mu) / (1 - mu), and F_z rises
    with the descent at (1 + mu) / (1 - mu) K_x (the lateral spring, 10 N/mm, compressed 1 m per m)."""
    robot = MujocoRobot(_config(mu=mu, chamfer=0.0005, k_rot=50.0), seed=0)
    robot.reset((3e-4, 0.0, -2e-4))
    rows = [r for r in _descend(robot, 3e-4, -2e-4, -4.8e-4, 0.001) if r[4] == ("cone",)]
    assert len(rows) > 60
    ratio = chamfer_force_ratio(mu)
    for _, _, _, w, _, _ in rows[20:]:
        assert w[2] / -w[0] == pytest.approx(ratio, rel=0.01)
    (_, z1, _, w1, _, _), (_, z2, _, w2, _, _) = rows[20], rows[-1]
    k_x = robot.config.robot.stiffness_n_per_m[0]
    # 5%: the contact's own stiffness (~2e6 N/m at this step) is in series with K_x = 1e4 N/m and
    # the chamfer's normal force: the penetration takes 1-3% of the descent
    assert (w2[2] - w1[2]) / (z1 - z2) == pytest.approx(ratio * k_x, rel=0.05)


def test_one_then_two_point_contact_matches_whitney() -> None:
    """A peg tilted 1 degree in the grasp, pushed against the bore's wall (8 mm in 8.04 mm, c = 0.005,
    mu = 0.3): in one-point contact F_z = mu F_x; the side meets the edge at the depth
    l = (D - d cos theta) / sin theta; in two-point contact the tilt is the geometry's and F_z is the
    planar force and moment balance with the wrist's K_x and K_theta."""
    mu, k_rot, tilt = 0.3, 2.0, math.radians(1.0)
    robot = MujocoRobot(_config(mu=mu, k_rot=k_rot, tilt_y_deg=1.0), seed=0)
    x_c = -(D_HOLE - D_PEG) / 2 - 50e-6  # the lateral spring pushes the rim onto the wall at -x
    robot.reset((-5e-6, 0.0, -1e-3))
    rows = _descend(robot, x_c, -1e-3, -3.4e-3, 0.001)  # 1 mm/s: quasi-static (the wrist's damper is 1%)
    one = [r for r in rows if r[4] == ("wall",)]
    two = [r for r in rows if r[4] == ("wall", "edge")]
    assert len(one) > 100 and len(two) > 100
    for _, _, _, w, _, _ in one[20:]:
        assert w[2] / w[0] == pytest.approx(mu, rel=0.01)
    x, z, theta, _, _, _ = two[0]
    r = D_PEG / 2
    depth = (r * math.sin(theta) - z) / math.cos(theta)  # along the peg, from its bottom to the edge
    assert depth == pytest.approx(two_point_depth(theta, D_HOLE, D_PEG), rel=0.03)
    k_x = robot.config.robot.stiffness_n_per_m[0]
    for x, z, theta, w, _, pen in two[120::40]:  # from 0.4 mm past the transition (its dynamics)
        corner_depth = -(z + r * math.sin(theta))
        # the geometry of two-point contact, with the bore wider by the contacts' penetrations
        # (the model's compliance: 1-2 um at these 1-3 N against the 40 um diametral clearance)
        assert theta == pytest.approx(two_point_tilt(corner_depth, D_HOLE + pen, D_PEG), rel=0.01)
        assert theta == pytest.approx(two_point_tilt(corner_depth, D_HOLE, D_PEG), rel=0.06)
        _, _, fz = two_point_forces(theta, x, z, hole_diameter=D_HOLE, peg_diameter=D_PEG, mu=mu,
                                    lateral_force=k_x * (x_c - x), moment=k_rot * (tilt - theta))
        assert w[2] == pytest.approx(fz, rel=0.05)
    assert two[-1][3][2] > 3 * one[-1][3][2]  # two-point contact: the insertion force climbs


def test_an_untilted_centred_peg_drops_in_untouched() -> None:
    robot = MujocoRobot(_config(chamfer=0.0005), seed=0)
    robot.reset((0.0, 0.0, 5e-4))
    rows = _descend(robot, 0.0, 5e-4, -3e-3, 0.01)
    assert all(r[4] == () for r in rows)
    assert rows[-1][1] < -2.4e-3  # (the z servo lags a 10 mm/s command by ~0.5 mm)


def test_friction_decides_a_straight_insertion_at_one_degree() -> None:
    """The same 1-degree grasp tilt in the 8.04 mm bore with the accommodation controller and no jam
    recovery: it slides in at mu = 0.16 and stalls in two-point contact at mu = 0.47 (friction acts in
    the bore; Whitney's wedging tilt is 2.0 deg and 0.62 deg there)."""
    from insertkit.config import load_config
    from insertkit.control.motion.descent import run_descent

    base = load_config(Path(__file__).resolve().parents[1] / "parts" / "cells" / "round_8mm_c0.02_chamfer0.5_compliant.toml")
    outcome = {}
    for mu in (0.16, 0.47):
        cfg = base.with_updates(robot={"grasp_tilt_deg": (0.0, 1.0)}, jam={"enabled": False},
                                sim={"contact": {**base.sim.contact.model_dump(), "friction": mu}})
        robot = MujocoRobot(cfg, seed=0)
        robot.reset((0.0, 0.0, cfg.descent.hover_height_m))
        robot.tare()
        outcome[mu] = run_descent(robot, cfg, target_xy=(0.0, 0.0), max_duration_s=4.0)
    assert outcome[0.16].inserted
    assert not outcome[0.47].inserted and outcome[0.47].final_position[2] < -1e-3  # stalled in the bore


def test_the_config_refuses_a_two_point_bore_it_cannot_simulate() -> None:
    from insertkit.config import validate_config

    with pytest.raises(ConfigError, match="compliant wrist"):
        validate_config({"sim": {"bore_contact": "two_point"}})
    with pytest.raises(ConfigError, match="round part"):
        validate_config({"sim": {"bore_contact": "two_point"}, "robot": {"rotational_stiffness_nm_per_rad": 5.0},
                         "geometry": {"shape": "rectangular", "peg_size_m": [0.016, 0.008], "hole_size_m": [0.0164, 0.0084]}})
    with pytest.raises(ConfigError, match="grasp_tilt_deg needs a compliant wrist"):
        validate_config({"robot": {"grasp_tilt_deg": [1.0, 0.0]}})


@pytest.mark.parametrize("offset_mm", [0.56, 0.66])
def test_a_rim_landing_on_the_flat_top_at_the_opening_rests_there(offset_mm: float) -> None:
    """A sharp peg whose rim lands on the flat top just outside a chamfered opening (radius
    b + c_h + 0.04 / 0.14 mm: within the plate-top face law's 0.2 mm edge break, which cannot reach the
    flat top there) rests on it, carried by the bore's rim contact, at the descent's own force; it
    does not fall into the cone (it did, 0.14 mm, and struck 310 N when the bore took it there)."""
    from insertkit.control.motion.descent import run_descent

    cfg = _config(mu=0.3, chamfer=5e-4, k_rot=20.0).with_updates(accommodation={"axes": ["x", "y", "z"]})
    robot = MujocoRobot(cfg, seed=1)
    aim = offset_mm * 1e-3 * np.array([math.cos(2.0), math.sin(2.0)])
    robot.reset((aim[0], aim[1], cfg.descent.hover_height_m))
    robot.tare()
    robot.track_substep_peak()
    res = run_descent(robot, cfg, target_xy=aim, max_duration_s=3.0)
    assert not res.inserted
    assert robot.tip_position[2] > -2e-5  # on the flat top, sunk microns, not down the cone
    assert robot.substep_peak_force_n < 20.0


def test_the_bore_takes_over_from_the_face_law_without_a_jump() -> None:
    """Where the bore engages on a peg the plate's face law carried (its rim 70 um into the flat top
    at the opening: the face law's sink on a thin crescent), the rim's force starts at the force the
    face law carried, and the carried-over sink is released at CARRY_RELEASE_M_S; without the
    carried force the same penetration is steel in steel, k * 70 um."""
    from insertkit.sim.contact.two_point_bore import CARRY_RELEASE_M_S

    rot = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    e = 0.5e-3 + 0.02e-3 + 0.1e-3  # the rim 0.1 mm beyond the chamfer's top edge, within the edge break
    tip = (e, 0.0, -7e-5)
    cold = _model(chamfer=5e-4)
    cold.wrench(tip, rot, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0))
    assert cold.engaged and cold.last_contacts[0].kind == "top"
    k = cold.stiffness((cold.last_contacts[0].point[0] - e, 0.0, 0.0), (0.0, 0.0, 1.0))[0]
    assert cold.last_normal_force == pytest.approx(k * 7e-5, rel=1e-6)
    assert cold.last_normal_force > 100.0
    warm = _model(chamfer=5e-4)
    warm.wrench(tip, rot, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0), carried_n=5.0)
    assert warm.last_normal_force == pytest.approx(5.0, rel=1e-6)
    dt = warm.params.timestep
    for _ in range(10):
        warm.wrench(tip, rot, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0), carried_n=5.0)
    assert warm.last_normal_force == pytest.approx(5.0 + k * CARRY_RELEASE_M_S * dt * 10, rel=1e-6)
