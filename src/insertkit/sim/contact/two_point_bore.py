"""Rigid round parts in the bore: one- and two-point contact with Coulomb stick-slip friction.

Why a contact model of its own
------------------------------
A tight fit fails where the peg meets the bore tilted: its bottom rim on the bore's wall on one
side and the bore's top edge on the peg's side on the other (two-point contact), friction at both
(Whitney, "Quasi-static assembly of compliantly supported rigid parts", J. Dyn. Sys. Meas. Control
104:65-77, 1982). The elastic foundation (:mod:`insertkit.sim.contact.foundation`) is a law for a face on
a plate; MuJoCo's ring of boxes is a polygon 1 um outside the circle, costly in contacts, and its
friction is the solver's. Here the parts are rigid round bodies whose contacts are found in closed
form each physics step, as points, and each point carries a penalty spring along its normal and
an elasto-plastic (bristle) Coulomb friction that truly sticks below ``mu f_n``: the peg can wedge
(held by its own contact forces) and jam (held against the applied wrench), as real tight fits do.
The model is chosen by ``sim.bore_contact = "two_point"``; it needs a compliant wrist
(``robot.rotational_stiffness_nm_per_rad``) and a round part with a sharp peg (a hole chamfer is
modelled). docs/contact-model.md gives the equations and what is not modelled.

Geometry (world frame, SI units; the plate top is z = 0, the hole axis vertical through the hole
centre ``H``; ``a`` the peg radius, ``b`` the hole radius, ``c_h`` the hole chamfer's width)
---------------------------------------------------------------------------------------------
* **The rim** (the peg's bottom edge, a circle of radius ``a`` about the tip ``T`` in the face
  plane) against the plate's material ``{rho > b, z < 0, z < rho - b - c_h}`` (``rho`` the
  horizontal distance from the hole axis): a convex region in (rho, z), so a rim point inside it
  leaves it by the nearest of its faces (the corner rule), with that face's normal: the bore wall
  (``rho - b``, normal ``-e_rho``), the chamfer's 45-degree cone (``(rho - b - c_h - z) / sqrt 2``,
  normal ``(-e_rho + z) / sqrt 2``) or the plate top (``-z``, normal ``+z``). The rim point that
  penetrates most is one contact: with ``E`` the tip's horizontal offset from ``H`` and ``U1, U2``
  the horizontal parts of the face's axes, ``rho - kappa z`` is to first order
  ``(E.U1 - kappa a u1z) cos phi + (E.U2 - kappa a u2z) sin phi`` (kappa = 0 wall, 1 cone, infinite
  top), whose maximum gives each face's candidate; one Newton step on the exact function refines it.
* **The bore's top edge** (a circle of radius ``b`` at ``z_e = -c_h``) against the peg's side (a
  cylinder of radius ``a`` about the axis ``n`` from the tip up): the edge point nearest the axis,
  penetration ``a - |(Q - T) - ((Q - T).n) n|`` where ``0 < (Q - T).n < peg length``, the force on
  the peg from ``Q`` towards the axis, ramped in over the first ``EDGE_RAMP_M`` (50 um) above the rim
  (there the rim's contact is the same corner). The side's penetration of the wall is largest at the ends of
  the part in the bore (the offset of the axis from the hole axis is linear along it, its norm
  convex): the rim and the edge level, so these two contacts are the whole bore.

Contact law (per contact ``i``; point ``P_i``, unit normal on the peg ``m_i``, lever
``r_i = P_i - T``, penetration ``delta_i``)
------------------------------------------------------------------------------------
``f_n = max(0, k_i delta_i - c_i v_n)``, ``v_n = (v + omega x r_i) . m_i``; friction from a bristle
``z_i`` (world, kept in the contact's tangent plane): ``z_i <- z_i + v_t dt``,
``f_t = -k_t z_i - c_t v_t``, and where ``|k_t z_i| > mu f_n`` the bristle is cut back to the
Coulomb limit (slip, ``f_t = -mu f_n z_i / |z_i|``). A contact that opens forgets its bristle.
Each stiffness is the stiffest the explicit step keeps stable on the contact's effective mass
(:meth:`TwoPointBore.stiffness`): ``k = beta m / dt^2``, ``beta = 0.4`` (``omega dt = 0.63``),
damping ratio 0.3; for the rim on the wall of a 1.1 kg arm at 1/2240 s (8 substeps) 2.2e6 N/m, so
a 9 N contact sinks 4 um. The penetration is the model's compliance in series with the wrist's
(docs/contact-model.md): it shrinks with ``dt^2``, so tight fits use 8 substeps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from insertkit.config import Config
from insertkit.errors import ConfigError
from insertkit.sim.contact.body import PegBody
from insertkit.sim.contact.foundation import ElasticFoundation
from insertkit.sim.contact.law import EDGE_BREAK_M, SQRT1_2, effective_peg_chamfer
from insertkit.sim.contact.solvers import Contact

__all__ = ["BoreContact", "BoreParams", "ContactPoint", "TwoPointBore"]

#: stiffness as a fraction of the explicit stability limit m / dt^2 (omega dt = sqrt(beta))
STIFFNESS_FRACTION = 0.4
#: damping ratio of each contact's normal and stick modes
DAMPING_RATIO = 0.3
#: the bore's top edge on the peg's side ramps in over this height above the rim (m)
EDGE_RAMP_M = 5e-5
#: the rate (m/s) at which the face law's sink, carried over into the rim's penetration where the bore
#: takes a peg the face law carried, is released: the descent's touchdown speed's order (2 mm/s),
#: so the release acts as a slow press, v sqrt(k m) = 3 N on the 1.1 kg arm, not an impact
CARRY_RELEASE_M_S = 2e-3


@dataclass(frozen=True, slots=True)
class BoreParams:
    """Geometry, friction and the integration constants of :class:`TwoPointBore` (SI units).

    Attributes:
        peg_radius: a (m). hole_radius: b (m). hole_chamfer: c_h, 45-degree chamfer width (m).
        peg_length: the peg's side above the tip (m). plate_thickness: the bore's depth (m).
        friction: Coulomb mu. timestep: the physics step dt (s).
        moving_mass: M, the translational mass at the tip (kg). inertia_tilt, inertia_twist: the
            peg's moments of inertia about the tip, about a horizontal axis and about its own axis,
            the wrist hinge's armature included (kg*m^2).
    """

    peg_radius: float
    hole_radius: float
    hole_chamfer: float
    peg_length: float
    plate_thickness: float
    friction: float
    timestep: float
    moving_mass: float
    inertia_tilt: float
    inertia_twist: float

    @classmethod
    def from_config(cls, config: Config) -> BoreParams:
        """The parameters of the point robot's bore (raises ConfigError where the model does not apply)."""
        check_applies(config)
        from insertkit.sim.scene import hinge_armature, timestep

        g, r = config.geometry, config.robot
        a, length, m_t = g.peg_radius_m, g.peg_length_m, r.tool_mass_kg
        arm = hinge_armature(config)  # as the scene's hinges (sim/scene.py): a solid cylinder about its tip
        return cls(
            peg_radius=a,
            hole_radius=g.hole_radius_m,
            hole_chamfer=g.hole_chamfer_m,
            peg_length=g.peg_length_m,
            plate_thickness=g.plate_thickness_m,
            friction=config.sim.contact.friction,
            timestep=timestep(config),
            moving_mass=r.mass_kg + r.tool_mass_kg,
            inertia_tilt=arm + m_t * (3.0 * a * a + length * length) / 12.0 + m_t * (length / 2.0) ** 2,
            inertia_twist=arm + 0.5 * m_t * a * a,
        )


def check_applies(config: Config) -> None:
    """Raise ConfigError where ``sim.bore_contact = "two_point"`` does not model the part or robot."""
    g = config.geometry
    if g.shape != "round":
        raise ConfigError("sim.bore_contact = 'two_point' models round parts (geometry.shape = 'round')")
    if g.peg_chamfer_m > 0.0:
        raise ConfigError(
            "sim.bore_contact = 'two_point' models a sharp peg (geometry.peg_chamfer_m = 0); "
            "put the lead-in on the hole (geometry.hole_chamfer_m)"
        )
    if config.robot.rotational_stiffness_nm_per_rad is None:
        raise ConfigError("sim.bore_contact = 'two_point' needs a compliant wrist (robot.rotational_stiffness_nm_per_rad)")
    if config.robot.backend != "point":
        raise ConfigError("sim.bore_contact = 'two_point' is built for the point robot (robot.backend = 'point')")


@dataclass(frozen=True, slots=True)
class ContactPoint:
    """One contact of the peg in the bore (world frame, SI units).

    Attributes:
        kind: "wall", "cone" or "top" (the rim on that face of the plate) or "edge" (the bore's top
            edge on the peg's side).
        point: (3,) contact point (m). normal: (3,) unit normal on the peg.
        penetration: delta (m, > 0). normal_force: f_n (N). friction: (3,) friction force on the peg (N).
        sticking: the bristle held (no slip) in this step.
    """

    kind: str
    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    penetration: float
    normal_force: float
    friction: tuple[float, float, float]
    sticking: bool


class TwoPointBore:
    """The rim and edge contacts of a rigid round peg in a rigid round bore (see the module docstring).

    Args:
        params: geometry, friction, step and masses.
    """

    def __init__(self, params: BoreParams) -> None:
        self.params = params
        p = params
        self._a, self._b, self._ch = p.peg_radius, p.hole_radius, p.hole_chamfer
        # the plate top's face law breaks a sharp peg's edge against a chamfered hole
        # (law.effective_peg_chamfer): its face cannot touch the flat top within this much of the opening
        self._band = effective_peg_chamfer(0.0, p.hole_chamfer)
        self._mu = p.friction
        self._dt = p.timestep
        self._inv_m = 1.0 / p.moving_mass
        self._inv_tilt = 1.0 / p.inertia_tilt
        self._inv_twist = 1.0 / p.inertia_twist
        self._z_edge = -p.hole_chamfer
        #: bristles (world, m) of the rim contact and of the edge contact
        self._bristle = {"rim": [0.0, 0.0, 0.0], "edge": [0.0, 0.0, 0.0]}
        self._carry = 0.0  # the face law's sink carried over into the rim's penetration (m)
        #: the rim is inside the hole's opening and below the plate top (latched until it is above)
        self.engaged = False
        # the contacts of the last wrench, as raw tuples (ContactPoint's fields): built on demand
        self._last: list[tuple] = []
        #: the total normal force (N) of the last wrench's contacts
        self.last_normal_force = 0.0

    # ------------------------------------------------------------------ geometry
    def _rim_point(
        self,
        tx: float,
        ty: float,
        tz: float,
        ex: float,
        ey: float,
        u1: tuple[float, float, float],
        u2: tuple[float, float, float],
        phi: float,
    ) -> tuple[float, float, float, float, float, float]:
        """Rim point at angle ``phi``: ``(x, y, z, rho, rx_h, ry_h)`` (rho and the unit radial direction)."""
        a = self._a
        c, s = math.cos(phi), math.sin(phi)
        ox, oy, oz = a * (c * u1[0] + s * u2[0]), a * (c * u1[1] + s * u2[1]), a * (c * u1[2] + s * u2[2])
        hx, hy = ex + ox, ey + oy
        rho = math.hypot(hx, hy)
        inv = 1.0 / rho if rho > 0.0 else 0.0
        return tx + ox, ty + oy, tz + oz, rho, hx * inv, hy * inv

    def _corner(self, rho: float, z: float) -> tuple[float, str]:
        """Penetration (m; <= 0: outside) of a point (rho, z) into the plate and the face it leaves by."""
        b, ch = self._b, self._ch
        if rho <= b or z >= 0.0 or z <= -self.params.plate_thickness:
            return 0.0, ""
        best, kind = rho - b, "wall"
        if -z < best:
            best, kind = -z, "top"
        if ch > 0.0:
            d_cone = (rho - b - ch - z) * SQRT1_2
            if d_cone <= 0.0:
                return 0.0, ""  # above the cone: in the lead-in's open space
            if d_cone < best:
                best, kind = d_cone, "cone"
        return best, kind

    def rim_contact(
        self,
        tip: tuple[float, float, float],
        u1: tuple[float, float, float],
        u2: tuple[float, float, float],
        hole: tuple[float, float],
    ) -> tuple[float, str, tuple[float, float, float], tuple[float, float, float], float]:
        """The rim point that penetrates the plate most.

        Returns:
            ``(delta, kind, point, normal, rho_max)``: penetration (m, 0 if none), the face ("wall",
            "cone", "top" or ""), the point (3,), the unit normal on the peg (3,), and the largest
            horizontal distance of the rim from the hole axis (m; the engagement test).
        """
        tx, ty, tz = tip
        ex, ey = tx - hole[0], ty - hole[1]
        a, b, ch = self._a, self._b, self._ch
        e_u1 = ex * u1[0] + ey * u1[1]
        e_u2 = ex * u2[0] + ey * u2[1]
        best = (0.0, "", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        # the wall's candidate (the rim point farthest from the hole axis) first: its rho is the
        # engagement test's; the cone's only where part of the rim is above the bore's top edge, the
        # top's only where the rim reaches beyond the opening
        phi = self._refine(tip, ex, ey, u1, u2, math.atan2(e_u2, e_u1), 0.0)
        cands = [(phi, self._rim_point(tx, ty, tz, ex, ey, u1, u2, phi))]
        rho_max = cands[0][1][3]
        reach_z = a * math.hypot(u1[2], u2[2])  # the rim's height above and below the tip
        if ch > 0.0 and tz + reach_z > -ch and tz - reach_z < 0.0:
            phi = math.atan2(e_u2 - a * u2[2], e_u1 - a * u1[2])
            phi = self._refine(tip, ex, ey, u1, u2, phi, 1.0)
            cands.append((phi, self._rim_point(tx, ty, tz, ex, ey, u1, u2, phi)))
        if rho_max > b + ch:
            phi = math.atan2(-u2[2], -u1[2])  # the lowest rim point
            cands.append((phi, self._rim_point(tx, ty, tz, ex, ey, u1, u2, phi)))
        for _, (px, py, pz, rho, rx, ry) in cands:
            delta, kind = self._corner(rho, pz)
            if delta > best[0]:
                if kind == "wall":
                    normal = (-rx, -ry, 0.0)
                elif kind == "top":
                    normal = (0.0, 0.0, 1.0)
                else:
                    normal = (-rx * SQRT1_2, -ry * SQRT1_2, SQRT1_2)
                best = (delta, kind, (px, py, pz), normal)
        return best[0], best[1], best[2], best[3], rho_max

    def _refine(
        self,
        tip: tuple[float, float, float],
        ex: float,
        ey: float,
        u1: tuple[float, float, float],
        u2: tuple[float, float, float],
        phi: float,
        kappa: float,
    ) -> float:
        """One Newton step on ``h(phi) = rho(phi) - kappa z(phi)`` with analytic derivatives.

        With ``P(phi) = E + a (cos phi U1 + sin phi U2)`` (horizontal), ``rho = |P|``,
        ``rho' = P . P' / rho`` and ``rho'' = (P' . P' + P . P'') / rho - (P . P')^2 / rho^3``
        (``P'' = E - P``); ``z = T_z + a (cos phi u1z + sin phi u2z)``.
        """
        a = self._a
        c, s = math.cos(phi), math.sin(phi)
        px, py = ex + a * (c * u1[0] + s * u2[0]), ey + a * (c * u1[1] + s * u2[1])
        dx, dy = a * (-s * u1[0] + c * u2[0]), a * (-s * u1[1] + c * u2[1])  # P_h'
        # P_h'' = -(P_h - E)
        qx, qy = -(px - ex), -(py - ey)
        rho2 = px * px + py * py
        if rho2 <= 0.0:
            return phi
        rho = math.sqrt(rho2)
        g1 = px * dx + py * dy  # rho rho'
        d1 = g1 / rho
        d2 = (dx * dx + dy * dy + px * qx + py * qy) / rho - g1 * g1 / (rho2 * rho)
        if kappa != 0.0:
            zp = a * (-s * u1[2] + c * u2[2])
            zpp = -a * (c * u1[2] + s * u2[2])
            d1 -= kappa * zp
            d2 -= kappa * zpp
        if d2 < 0.0:
            return phi + max(-0.5, min(0.5, -d1 / d2))
        return phi

    def edge_contact(
        self, tip: tuple[float, float, float], n: tuple[float, float, float], hole: tuple[float, float]
    ) -> tuple[float, tuple[float, float, float], tuple[float, float, float]]:
        """The bore's top edge on the peg's side: ``(delta, point, normal)`` (delta 0: no contact)."""
        tx, ty, tz = tip
        nx, ny, nz = n
        hx, hy = hole
        b, ze = self._b, self._z_edge
        if tz >= ze or nz <= 0.5:
            return 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)  # the tip has not passed the edge
        t_e = (ze - tz) / nz
        ax, ay = tx + t_e * nx - hx, ty + t_e * ny - hy  # the axis at the edge's height, from H
        off = math.hypot(ax, ay)
        cands = [math.atan2(ay, ax)] if off > 1e-12 else []
        # the tilt's directions matter only where the axis is nearer the hole's axis than the
        # tilted side's section is wider than the peg, a (1 / n_z - 1)
        if off <= 2.0 * self._a * (1.0 / nz - 1.0) + 1e-9:
            cands += [math.atan2(ny, nx), math.atan2(-ny, -nx)]
        dz = ze - tz

        def dist2(psi: float) -> float:
            dx, dy = hx + b * math.cos(psi) - tx, hy + b * math.sin(psi) - ty
            s = dx * nx + dy * ny + dz * nz
            return dx * dx + dy * dy + dz * dz - s * s

        psi = min(cands, key=dist2) if len(cands) > 1 else cands[0]
        # one Newton step with analytic derivatives: D = Q - T, Q' = b(-sin, cos, 0), Q'' = -b(cos, sin, 0)
        cp, sp = math.cos(psi), math.sin(psi)
        dx, dy = hx + b * cp - tx, hy + b * sp - ty
        qx, qy = -b * sp, b * cp
        sd = dx * nx + dy * ny + dz * nz
        sq = qx * nx + qy * ny
        f1 = 2.0 * (dx * qx + dy * qy) - 2.0 * sd * sq
        f2 = 2.0 * (b * b - b * (dx * cp + dy * sp)) - 2.0 * (sq * sq - sd * b * (cp * nx + sp * ny))
        if f2 > 0.0:
            psi -= max(-0.5, min(0.5, f1 / f2))
        qx, qy = hx + b * math.cos(psi), hy + b * math.sin(psi)
        dx, dy, dz = qx - tx, qy - ty, ze - tz
        s = dx * nx + dy * ny + dz * nz
        if not 0.0 < s < self.params.peg_length:
            return 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        px, py, pz = dx - s * nx, dy - s * ny, dz - s * nz  # from the axis to Q, perpendicular to it
        dist = math.sqrt(px * px + py * py + pz * pz)
        # where the edge is still at the peg's bottom corner (s < EDGE_RAMP_M) the rim's contact is
        # the same corner: the edge's penetration ramps in from zero there, so neither the contact
        # nor its force jumps when the edge passes the rim
        delta = (self._a - dist) * min(1.0, s / EDGE_RAMP_M)
        if delta <= 0.0 or dist == 0.0:
            return 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        return delta, (qx, qy, ze), (-px / dist, -py / dist, -pz / dist)

    # ------------------------------------------------------------------ engagement and forces
    def update_engaged(
        self, tip: tuple[float, float, float], n: tuple[float, float, float], rho_max: float, kind: str = ""
    ) -> bool:
        """Latch the bore on when the rim is below the plate top and inside the opening (radius
        ``b + c_h``) or within the face law's edge break of it (``law.EDGE_BREAK_M`` on a chamfered
        hole: there the face law's broken edge does not reach the flat top, and a peg carried by
        nothing fell 0.14 mm into the cone before the bore took it, at 310 N); off when the whole rim
        is above the plate top again, or the rim reaches ``law.EDGE_BREAK_M`` beyond that band with the
        tip above the bore's top edge (slid out over the flat top). The bore's contacts are the rim's
        deepest point and the edge, so it must not hold a face that rests on the flat top beyond that:
        a tilted peg slid 3.5 mm off the hole under a spiral's press, the bore still latched, lost the
        plate's support where its low rim point crossed the chamfer and struck 26-100 N.
        A rim pressing on the chamfer or the wall (``kind``) within ``law.EDGE_BREAK_M`` of the opening
        is the bore's too (a sharp hole's rim dipping past its edge on a re-entry). Where the bore
        takes over a peg the face law carried, ``carried_n`` keeps the switch slow (:meth:`wrench`)."""
        lowest = tip[2] - self._a * math.sqrt(max(0.0, 1.0 - n[2] * n[2]))
        if lowest >= 0.0:
            if self.engaged:
                self.reset()
            return False
        opening = self._b + self._ch
        if self.engaged and tip[2] > -self._ch and rho_max > opening + self._band + EDGE_BREAK_M:
            self.reset()  # slid out over the flat top, the tip not in the bore: the face law's again
            return False
        if not self.engaged and (
            rho_max <= opening + self._band or (kind in ("cone", "wall") and rho_max <= opening + EDGE_BREAK_M)
        ):
            self.engaged = True
        return self.engaged

    def wrench(
        self,
        tip: tuple[float, float, float],
        rot: Sequence[float],
        v: tuple[float, float, float],
        omega: tuple[float, float, float],
        hole: tuple[float, float],
        carried_n: float = 0.0,
    ) -> tuple[float, float, float, float, float, float] | None:
        """The bore's wrench on the peg, or None where the bore is not engaged (the plate's face
        contact, :mod:`insertkit.sim.contact.foundation`, applies there).

        Args:
            tip: (3,) tip (bottom-face centre) position (m), world. rot: (9,) row-major peg
                orientation (peg frame -> world; the axis is its z column). v: (3,) tip velocity
                (m/s). omega: (3,) angular velocity (rad/s). hole: (2,) hole centre (m). All world.
            carried_n: the normal force (N) the plate's face law carried in the previous step. Where
                the bore takes over a peg the face law carried, the rim's penetration beyond what
                carries that force is the face law's sink (its broken edge, soft foundation), not
                steel in steel: it is carried over and released at :data:`CARRY_RELEASE_M_S`, so
                the switch of laws is no impact (it struck 113 N at a 5 N press).

        Returns:
            ``(Fx, Fy, Fz, Mx, My, Mz)``: force (N) and moment about the tip (N*m), world.
        """
        u1 = (rot[0], rot[3], rot[6])
        u2 = (rot[1], rot[4], rot[7])
        n = (rot[2], rot[5], rot[8])
        d_rim, kind, p_rim, m_rim, rho_max = self.rim_contact(tip, u1, u2, hole)
        self._last = []
        self.last_normal_force = 0.0
        was = self.engaged
        if not self.update_engaged(tip, n, rho_max, kind):
            return None
        if not was and carried_n > 0.0 and d_rim > 0.0:
            k_rim = self.stiffness((p_rim[0] - tip[0], p_rim[1] - tip[1], p_rim[2] - tip[2]), m_rim)[0]
            self._carry = max(0.0, d_rim - carried_n / k_rim)
        if self._carry > 0.0:
            d_rim = max(0.0, d_rim - self._carry)
            self._carry = max(0.0, self._carry - CARRY_RELEASE_M_S * self._dt)
        d_edge, p_edge, m_edge = self.edge_contact(tip, n, hole)
        out = [0.0] * 6
        if d_rim > 0.0:
            self._contact_force("rim", d_rim, p_rim, m_rim, kind, tip, v, omega, out)
        else:
            self._bristle["rim"] = [0.0, 0.0, 0.0]
        if d_edge > 0.0:
            self._contact_force("edge", d_edge, p_edge, m_edge, "edge", tip, v, omega, out)
        else:
            self._bristle["edge"] = [0.0, 0.0, 0.0]
        return out[0], out[1], out[2], out[3], out[4], out[5]

    @property
    def last_contacts(self) -> tuple[ContactPoint, ...]:
        """The contacts of the last :meth:`wrench` (none where the bore was not engaged)."""
        return tuple(ContactPoint(*c) for c in self._last)

    def stiffness(
        self, lever: tuple[float, float, float], normal: tuple[float, float, float]
    ) -> tuple[float, float, float, float]:
        """``(k_n, c_n, k_t, c_t)`` of a contact at ``lever`` (m, from the tip) with ``normal``.

        The stiffness is ``beta m / dt^2`` on the contact's effective mass ``m = 1 / w``: along the
        normal ``w_n = 1 / M + |(r x n)_h|^2 / I_tilt + (r x n)_z^2 / I_twist``; for the bristle the
        bound over all tangent directions ``w_t = 1 / M + |r|^2 / I_twist``.
        """
        rx, ry, rz = lever
        nx, ny, nz = normal
        cx, cy, cz = ry * nz - rz * ny, rz * nx - rx * nz, rx * ny - ry * nx
        w_n = self._inv_m + (cx * cx + cy * cy) * self._inv_tilt + cz * cz * self._inv_twist
        w_t = self._inv_m + (rx * rx + ry * ry + rz * rz) * self._inv_twist
        scale = STIFFNESS_FRACTION / (self._dt * self._dt)
        k_n, k_t = scale / w_n, scale / w_t
        two_zeta = 2.0 * DAMPING_RATIO
        return k_n, two_zeta * math.sqrt(k_n / w_n), k_t, two_zeta * math.sqrt(k_t / w_t)

    def _contact_force(
        self,
        slot: str,
        delta: float,
        point: tuple[float, float, float],
        normal: tuple[float, float, float],
        kind: str,
        tip: tuple[float, float, float],
        v: tuple[float, float, float],
        omega: tuple[float, float, float],
        out: list[float],
    ) -> None:
        rx, ry, rz = point[0] - tip[0], point[1] - tip[1], point[2] - tip[2]
        k, c, kt, ct = self.stiffness((rx, ry, rz), normal)
        wx, wy, wz = omega
        vx = v[0] + wy * rz - wz * ry
        vy = v[1] + wz * rx - wx * rz
        vz = v[2] + wx * ry - wy * rx
        mx, my, mz = normal
        vn = vx * mx + vy * my + vz * mz
        fn = k * delta - c * vn
        z = self._bristle[slot]
        if fn <= 0.0:
            self._bristle[slot] = [0.0, 0.0, 0.0]
            return
        vtx, vty, vtz = vx - vn * mx, vy - vn * my, vz - vn * mz
        # the bristle stays in the tangent plane as the contact moves round the bore
        zn = z[0] * mx + z[1] * my + z[2] * mz
        zx = z[0] - zn * mx + vtx * self._dt
        zy = z[1] - zn * my + vty * self._dt
        zz = z[2] - zn * mz + vtz * self._dt
        ftx, fty, ftz = -kt * zx - ct * vtx, -kt * zy - ct * vty, -kt * zz - ct * vtz
        limit = self._mu * fn
        ft = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
        sticking = ft <= limit
        if not sticking:
            zl = math.sqrt(zx * zx + zy * zy + zz * zz)
            if zl > 0.0:  # slip: the bristle at the Coulomb limit, the force opposite it
                scale = limit / (kt * zl)
                zx, zy, zz = zx * scale, zy * scale, zz * scale
                ftx, fty, ftz = -kt * zx, -kt * zy, -kt * zz
            else:
                ftx, fty, ftz = (ftx * limit / ft, fty * limit / ft, ftz * limit / ft)
        self._bristle[slot] = [zx, zy, zz]
        fx, fy, fz = fn * mx + ftx, fn * my + fty, fn * mz + ftz
        out[0] += fx
        out[1] += fy
        out[2] += fz
        out[3] += ry * fz - rz * fy
        out[4] += rz * fx - rx * fz
        out[5] += rx * fy - ry * fx
        self._last.append((kind, point, normal, delta, fn, (ftx, fty, ftz), sticking))
        self.last_normal_force += fn

    def reset(self) -> None:
        """Forget the contact history (bristles, engagement); call after teleporting the peg."""
        self._bristle = {"rim": [0.0, 0.0, 0.0], "edge": [0.0, 0.0, 0.0]}
        self.engaged = False
        self._carry = 0.0  # the face law's sink carried over into the rim's penetration (m)
        self._last = []
        self.last_normal_force = 0.0


class BoreContact:
    """:class:`TwoPointBore` on a peg body: the bore's wrench where it is engaged, the plate top's
    solver elsewhere; MuJoCo's wall ring is made non-colliding (the bore is this model's).

    Args:
        config: the part, friction and step (:meth:`BoreParams.from_config`).
        body: the peg.
        foundation: the plate top's law (its diagnostics carry the bore's normal force).
        surface: the plate top's solver, used where the bore is not engaged.
    """

    def __init__(self, config: Config, body: PegBody, foundation: ElasticFoundation, surface: Contact) -> None:
        self.model = TwoPointBore(BoreParams.from_config(config))
        self._body = body
        self._foundation = foundation
        self._surface = surface
        m = body.model
        for i in range(m.ngeom):
            name = m.geom(i).name
            if name.startswith("wall"):
                m.geom_contype[i] = 0
                m.geom_conaffinity[i] = 0

    def apply(self) -> None:
        """The contact of one physics step (between ``mj_step1`` and ``mj_step2``)."""
        b = self._body
        f = self._foundation
        tip = b.xpos.tolist()
        rot = b.xmat.tolist()
        if not self.model.engaged and tip[2] - self.model.params.peg_radius * math.hypot(rot[6], rot[7]) > 0.0:
            # the whole rim above the plate top: nothing touches (the plate's face contact is zero too)
            b.clear()
            f.last_normal_force = 0.0
            f.last_area = 0.0
            return
        v = b.qvel[0:3].tolist()
        w = b.cvel[0:3].tolist()
        res = self.model.wrench(
            (tip[0], tip[1], tip[2]), rot, (v[0], v[1], v[2]), (w[0], w[1], w[2]), (b.hx, b.hy), f.last_normal_force
        )
        if res is None:
            self._surface.apply()
            return
        fx, fy, fz, mx, my, mz = res
        com = b.xipos.tolist()
        dx, dy, dz = tip[0] - com[0], tip[1] - com[1], tip[2] - com[2]
        b.xfrc[:] = (fx, fy, fz, mx + dy * fz - dz * fy, my + dz * fx - dx * fz, mz + dx * fy - dy * fx)
        b.fw[:] = res
        f.last_normal_force = self.model.last_normal_force
        f.last_area = 0.0

    def reset(self) -> None:
        """Forget the contact history (a teleport)."""
        self.model.reset()
        self._surface.reset()
