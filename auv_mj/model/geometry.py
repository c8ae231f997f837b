"""Vehicle geometry derived from the parameters: meshes and mass properties.

Every visual mesh is generated here with trimesh from :class:`~auv_mj.base.params.VehicleParams`,
and the same meshes serve the MJCF (written as STL assets) and the rerun recordings.
The hull mesh is also the hull's displaced volume: its volume and centroid are the
hull's buoyancy and centre of buoyancy used by the physics; the parts of the other
meshes aft of the stern plane give the wrist's, duct's and screw's own buoyancy.

Frames (all right-handed, metres):

* hull frame H: x forward, y left, z up (FLU), origin at mid-length on the hull axis;
  the nose tip is at x = +L/2 and the stern plane at x = -L/2;
* wrist base frame W: origin at the mechanism centre O (on the hull axis, at the stern
  plane moved forward by ``wrist.centre_setback``), z_W along the common actuator axis
  (= hull +x), orientation ``R_BODY_WRIST`` (see :mod:`auv_mj.kinematics.wrist`).

Every body of the wrist and the drive train is authored in the assembled home pose
with its frame at O and oriented as W, so that all joint axes pass through O and the
meshes of those bodies are expressed in W coordinates.

Mass model: each body's mass is a parameter (the hull's is derived, below); its
inertia is that of its mesh at uniform density. The hull's dry mass closes the
weight budget, ``m_total = buoyancy_ratio * rho * V``, V the hull's volume plus (with
``[hydro] appendage_buoyancy``) what the wrist, duct and drive displace aft of the
stern plane (``appendages``), and the
hull's centre of mass is placed so that the whole vehicle's centre of mass, at home,
lies ``cg_below_cb`` below and ``cg_forward_of_cb`` ahead of the centre of that
volume (``vehicle_centre_of_buoyancy``).
The hull inertia is the uniform-solid hull's, about that point (a documented
simplification: payload layout is unknown).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np
import trimesh

from auv_mj.base.frames import R_BODY_WRIST, rot_axis
from auv_mj.base.params import ParamsError, VehicleParams
from auv_mj.kinematics.wrist import SphericalWrist
from auv_mj.physics.hull import hull_profile

__all__ = [
    "BodyGeometry",
    "VehicleGeometry",
]

_HULL_SECTIONS = 72  # facets around the hull axis (volume error ~0.13 %)
_ARC_SEGMENTS = 24


# --------------------------------------------------------------------------------------
# Mesh primitives
# --------------------------------------------------------------------------------------
def _closed_slab(outer: np.ndarray, inner: np.ndarray) -> trimesh.Trimesh:
    """Close two (nu, nv, 3) vertex grids of the same topology into a watertight solid.

    ``outer`` and ``inner`` are the two faces of a thin plate (a blade, a link band);
    the four border strips are stitched. Normals are fixed to point outward.
    """
    nu, nv, _ = outer.shape
    verts = np.concatenate([outer.reshape(-1, 3), inner.reshape(-1, 3)])
    off = nu * nv

    def idx(i, j, k=0):
        return k * off + i * nv + j

    faces = []
    for i in range(nu - 1):
        for j in range(nv - 1):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            faces += [(a, b, c), (a, c, d)]
            a, b, c, d = (x + off for x in (a, b, c, d))
            faces += [(a, c, b), (a, d, c)]
    border = (
        [idx(i, 0) for i in range(nu)]
        + [idx(nu - 1, j) for j in range(1, nv)]
        + [idx(i, nv - 1) for i in range(nu - 2, -1, -1)]
        + [idx(0, j) for j in range(nv - 2, 0, -1)]
    )
    for k in range(len(border)):
        a, b = border[k], border[(k + 1) % len(border)]
        faces += [(a, b + off, b), (a, a + off, b + off)]
    mesh = trimesh.Trimesh(verts, np.array(faces), process=True)
    trimesh.repair.fix_normals(mesh)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _frame_for_axis(axis: np.ndarray) -> np.ndarray:
    """A 4x4 transform whose z axis is ``axis`` (unit), origin at 0."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, np.cross(z, x), z
    return T


def _cylinder_along(axis, start: float, stop: float, radius: float, sections=24):
    """Solid cylinder of ``radius`` on the line through 0 along ``axis``, from ``start``
    to ``stop`` (distances along the axis)."""
    T = _frame_for_axis(np.asarray(axis, dtype=float))
    T[:3, 3] = T[:3, 2] * 0.5 * (start + stop)
    return trimesh.creation.cylinder(
        radius=radius, height=abs(stop - start), sections=sections, transform=T
    )


def _spherical_arc(a, b, radius: float, width: float, thickness: float) -> trimesh.Trimesh:
    """A curved band on the sphere of ``radius`` about O, along the great circle from
    unit vector ``a`` to unit vector ``b`` (a spherical link of the wrist)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    angle = math.acos(np.clip(a @ b, -1.0, 1.0))
    normal = np.cross(a, b)
    normal /= np.linalg.norm(normal)
    s = np.linspace(0.0, 1.0, _ARC_SEGMENTS + 1)
    ws = np.array([-0.5, 0.5]) * width
    outer = np.empty((len(s), 2, 3))
    inner = np.empty_like(outer)
    for i, si in enumerate(s):
        radial = rot_axis(normal, si * angle) @ a
        for j, wj in enumerate(ws):
            # The band is ruled across the arc, along the normal of its plane.
            outer[i, j] = (radius + thickness / 2) * radial + wj * normal
            inner[i, j] = (radius - thickness / 2) * radial + wj * normal
    return _closed_slab(outer, inner)


def _hull_mesh(p: VehicleParams) -> trimesh.Trimesh:
    prof = hull_profile(p)
    # trimesh.revolve turns a (radius, height) line about z; close it on the axis.
    line = np.vstack([[0.0, prof[0, 0]], prof[:, ::-1], [0.0, prof[-1, 0]]])
    mesh = trimesh.creation.revolve(line, sections=_HULL_SECTIONS)
    # z (hull axis in the revolve frame) -> hull x.
    to_hull = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    mesh.apply_transform(to_hull)
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _screw_mesh(p: VehicleParams, axial: float) -> trimesh.Trimesh:
    """Hub plus Z helicoidal blades in W coordinates, disc plane at z_W = ``axial``."""
    s = p.screw
    R, r_h = s.diameter / 2, s.hub_diameter / 2
    pitch = s.pitch_ratio * s.diameter  # m per revolution
    # Elliptic chord distribution with the blade-area ratio: Z * int c dr = Ae/A0 pi R^2.
    c_max = 4 * s.blade_area_ratio * math.pi * R**2 / (s.blades * math.pi * (R - r_h))
    thickness = 0.004
    hub_half = s.hub_length / 2
    parts = [_cylinder_along([0, 0, 1], axial - hub_half, axial + hub_half, r_h)]
    rs = np.linspace(r_h * 0.9, R, 10)
    for k in range(s.blades):
        phi0 = 2 * math.pi * k / s.blades
        nv = 7
        outer = np.empty((len(rs), nv, 3))
        inner = np.empty_like(outer)
        for i, r in enumerate(rs):
            xi = (r - r_h) / (R - r_h)
            chord = max(c_max * math.sqrt(max(1 - (2 * xi - 1) ** 2, 0.0)), 0.2 * c_max)
            helix = math.hypot(r, pitch / (2 * math.pi))
            half = 0.5 * chord / helix  # angular half-width (rad)
            for j, t in enumerate(np.linspace(-half, half, nv)):
                phi = phi0 + t
                z = axial + pitch * t / (2 * math.pi)
                outer[i, j] = (r * math.cos(phi), r * math.sin(phi), z + thickness / 2)
                inner[i, j] = (r * math.cos(phi), r * math.sin(phi), z - thickness / 2)
        parts.append(_closed_slab(outer, inner))
    return trimesh.util.concatenate(parts)


def _duct_mesh(p: VehicleParams, axial: float) -> trimesh.Trimesh:
    """Nozzle, stator hub and fins in W coordinates, mid-plane at z_W = ``axial``."""
    d = p.duct
    r_in = d.inner_diameter / 2
    T = np.eye(4)
    T[2, 3] = axial
    parts = [
        trimesh.creation.annulus(
            r_min=r_in, r_max=r_in + d.wall_thickness, height=d.chord, sections=64, transform=T
        )
    ]
    fin_z = axial - d.fin_offset
    r_h = d.hub_diameter / 2
    parts.append(_cylinder_along([0, 0, 1], fin_z - d.fin_chord, fin_z + d.fin_chord, r_h))
    for k in range(d.fin_count):
        phi = 2 * math.pi * k / d.fin_count
        length = r_in - r_h + 0.004
        box = trimesh.creation.box(extents=[length, 0.003, d.fin_chord])
        M = np.eye(4)
        M[:3, :3] = rot_axis([0, 0, 1], phi) @ rot_axis([1, 0, 0], d.fin_pitch)
        M[:3, 3] = rot_axis([0, 0, 1], phi) @ np.array([r_h + length / 2 - 0.002, 0, 0])
        M[2, 3] = fin_z
        box.apply_transform(M)
        parts.append(box)
    return trimesh.util.concatenate(parts)


# --------------------------------------------------------------------------------------
# Bodies
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BodyGeometry:
    """One rigid body: its mesh and mass properties, in the body frame.

    Attributes:
        name: MJCF body name.
        mesh: visual mesh in the body frame (m).
        mass: kg.
        com: centre of mass in the body frame (m).
        inertia: 3x3 inertia tensor about ``com``, body-frame axes (kg m^2).
        rgba: display colour.
    """

    name: str
    mesh: trimesh.Trimesh
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)


def _uniform(name: str, mesh: trimesh.Trimesh, mass: float, rgba) -> BodyGeometry:
    """Body of uniform density: the mesh's centroid and inertia, scaled to ``mass``."""
    volume = float(mesh.volume)
    if volume <= 0:
        raise ValueError(f"mesh of body {name!r} has no volume")
    mesh = mesh.copy()
    mesh.density = mass / volume
    return BodyGeometry(
        name=name,
        mesh=mesh,
        mass=mass,
        com=np.array(mesh.center_mass),
        inertia=np.array(mesh.moment_inertia),
        rgba=rgba,
    )


def _volume_behind(mesh: trimesh.Trimesh, z0: float) -> tuple[float, np.ndarray]:
    """Volume (m^3) and centroid of the part of a closed mesh with z < z0.

    Each triangle is clipped to the half-space (one Sutherland-Hodgman pass) and the
    pieces are summed as signed tetrahedra with their apex on the plane z = z0: the
    cap that would close the cut lies in that plane, so its tetrahedra have no volume
    and need not be built (divergence theorem).
    """
    apex = np.array([0.0, 0.0, z0])
    vol, moment = 0.0, np.zeros(3)
    tri = mesh.vertices[mesh.faces] - apex
    side = tri[:, :, 2] < 0.0
    for t, inside in zip(tri, side):
        if not inside.any():
            continue
        if inside.all():
            polys = t
        else:
            pts = []
            for i in range(3):
                a, b = t[i], t[(i + 1) % 3]
                ia, ib = inside[i], inside[(i + 1) % 3]
                if ia:
                    pts.append(a)
                if ia != ib:
                    pts.append(a + (b - a) * (a[2] / (a[2] - b[2])))
            polys = np.array(pts)
        for k in range(1, len(polys) - 1):
            a, b, c = polys[0], polys[k], polys[k + 1]
            v = float(np.dot(a, np.cross(b, c))) / 6.0
            vol += v
            moment += v * (a + b + c) / 4.0
    if vol <= 0.0:
        return 0.0, np.zeros(3)
    return vol, moment / vol + apex


_STEEL = (0.62, 0.64, 0.68, 1.0)
_LINK = (0.85, 0.55, 0.15, 1.0)
_DISTAL = (0.20, 0.45, 0.80, 1.0)
_BRONZE = (0.80, 0.60, 0.25, 1.0)
_DUCT = (0.15, 0.15, 0.17, 1.0)
_HULL = (0.95, 0.85, 0.10, 0.45)  # translucent, so the wrist bay stays visible


@dataclass(frozen=True)
class VehicleGeometry:
    """All derived geometry of a vehicle. Build with :meth:`from_params`.

    Attributes:
        params: the source parameters.
        wrist: the analytic wrist kinematics with the same alpha1, alpha2.
        centre: mechanism centre O in the hull frame (m).
        bodies: name -> :class:`BodyGeometry`; the wrist and drive bodies are in W.
        appendages: name -> (volume m^3, centroid in W) of what each wrist, duct and
            drive body displaces aft of the stern plane at home (the rest of them sits
            inside the hull's envelope, whose mesh volume already counts it); empty
            unless ``[hydro] appendage_buoyancy``.
    """

    params: VehicleParams
    wrist: SphericalWrist
    centre: np.ndarray
    bodies: dict[str, BodyGeometry] = field(repr=False)
    appendages: dict[str, tuple[float, np.ndarray]] = field(default_factory=dict, repr=False)

    @classmethod
    def from_params(cls, p: VehicleParams) -> "VehicleGeometry":
        """The geometry of ``p``: a pure function of the parameters, so it is built once
        per process for equal parameters (the meshes' mass properties cost about 70 ms,
        once per simulator otherwise) and shared; its arrays are read-only, so that no
        holder can change what another one sees."""
        return _geometry_of(p)

    @classmethod
    def _build(cls, p: VehicleParams) -> "VehicleGeometry":
        N = _names()
        wrist = SphericalWrist(p.wrist.alpha1, p.wrist.alpha2)
        w = p.wrist
        centre = np.array([-p.hull.length / 2 + w.centre_setback, 0.0, 0.0])
        theta0 = wrist.home_theta()
        u = np.array([0.0, 0.0, 1.0])
        w0 = wrist.w(theta0)
        v0 = wrist.v(np.eye(3))
        bodies: dict[str, BodyGeometry] = {}

        pin = w.link_width / 4
        for i in range(3):
            hub_len = 0.012
            hub_at = w.proximal_radius - 0.02 - hub_len * i  # nested coaxial drums
            prox = trimesh.util.concatenate(
                [
                    _spherical_arc(u, w0[i], w.proximal_radius, w.link_width, w.link_thickness),
                    _cylinder_along(u, hub_at - hub_len, hub_at + 0.006, 0.02 + 0.006 * i),
                ]
            )
            bodies[N.WRIST_PROXIMAL[i]] = _uniform(N.WRIST_PROXIMAL[i], prox, w.proximal_mass, _LINK)
            dist = trimesh.util.concatenate(
                [
                    _spherical_arc(w0[i], v0[i], w.distal_radius, w.link_width, w.link_thickness),
                    _cylinder_along(w0[i], w.proximal_radius - 0.006, w.distal_radius, pin),
                ]
            )
            bodies[N.WRIST_DISTAL[i]] = _uniform(N.WRIST_DISTAL[i], dist, w.distal_mass, _DISTAL)

        outer = w.distal_radius + w.link_thickness
        ring_T = np.eye(4)
        platform_parts = [
            trimesh.creation.annulus(
                r_min=outer, r_max=outer + 0.01, height=w.link_width, sections=64,
                transform=ring_T,
            ),
            _cylinder_along(v0[0], w.distal_radius - 0.004, outer + 0.004, pin * 1.5),
        ]
        duct_front = -(p.duct.offset - p.duct.chord / 2)
        for i in range(3):  # struts from the ring aft to the nozzle
            strut = _cylinder_along([0, 0, 1], duct_front - 0.01, 0.0, 0.004)
            strut.apply_translation((outer + 0.005) * v0[i])
            platform_parts.append(strut)
        bodies[N.WRIST_PLATFORM] = _uniform(
            N.WRIST_PLATFORM, trimesh.util.concatenate(platform_parts), w.platform_mass, _STEEL
        )
        for i in (1, 2):
            bearing = _cylinder_along(v0[i], w.distal_radius - 0.004, outer + 0.004, pin * 1.5)
            bodies[N.WRIST_BEARING[i]] = _uniform(N.WRIST_BEARING[i], bearing, w.bearing_mass, _STEEL)

        bodies[N.DUCT] = _uniform(N.DUCT, _duct_mesh(p, -p.duct.offset), p.duct.mass, _DUCT)
        bodies[N.SCREW] = _uniform(N.SCREW, _screw_mesh(p, -p.duct.offset), p.screw.mass, _BRONZE)

        dr = p.drive
        arm = dr.cross_arm
        shaft = _cylinder_along(u, arm, dr.shaft_end, dr.shaft_radius)
        bodies[N.SHAFT] = _uniform(N.SHAFT, shaft, dr.shaft_mass, _STEEL)
        cross = trimesh.util.concatenate(
            [
                _cylinder_along([1, 0, 0], -arm, arm, dr.cross_radius),
                _cylinder_along([0, 1, 0], -arm, arm, dr.cross_radius),
            ]
        )
        bodies[N.CROSS] = _uniform(N.CROSS, cross, dr.cross_mass, _STEEL)
        bodies[N.YOKE] = _uniform(
            N.YOKE,  # from the screw hub's forward face to the cross
            _cylinder_along(u, -p.duct.offset + p.screw.hub_length / 2, -arm, dr.yoke_radius),
            dr.yoke_mass, _STEEL,
        )

        # What the wrist, duct and drive displace outside the hull: the parts of their
        # meshes aft of the stern plane, at home ([hydro] appendage_buoyancy;
        # docs/fidelity.md).
        z_stern = -w.centre_setback  # the stern plane in W (z_W = hull +x, O at setback)
        appendages = {}
        for name, b in bodies.items() if p.hydro.appendage_buoyancy else ():
            v, c = _volume_behind(b.mesh, z_stern)
            if v > 0.0:
                appendages[name] = (v, c)
        # Hull: closes the weight budget and places the vehicle's centre of gravity.
        hull_mesh = _hull_mesh(p)
        v_hull = float(hull_mesh.volume)
        volume = v_hull + sum(v for v, _ in appendages.values())
        cob = (v_hull * np.array(hull_mesh.center_mass) + sum(
            v * (centre + R_BODY_WRIST @ c) for v, c in appendages.values())) / volume
        m_total = p.hull.buoyancy_ratio * p.water.density * volume
        m_other = sum(b.mass for b in bodies.values())
        m_hull = m_total - m_other
        if m_hull <= 0:
            raise ParamsError(
                f"[hull] buoyancy_ratio = {p.hull.buoyancy_ratio:g}: the hull's derived dry"
                f" mass {m_hull:.3f} kg is not positive (buoyancy_ratio x [water] density"
                f" {p.water.density:g} x displaced volume {volume:.4g} m^3 = {m_total:.4g} kg,"
                f" of which the other parts weigh {m_other:.3f} kg)"
            )
        target = cob + np.array([p.hull.cg_forward_of_cb, 0.0, -p.hull.cg_below_cb])
        moment_other = sum(b.mass * (centre + R_BODY_WRIST @ b.com) for b in bodies.values())
        hull_com = (m_total * target - moment_other) / m_hull
        shape = _uniform(N.HULL, hull_mesh, m_hull, _HULL)
        bodies[N.HULL] = BodyGeometry(
            name=N.HULL, mesh=shape.mesh, mass=m_hull, com=hull_com, inertia=shape.inertia,
            rgba=_HULL,
        )
        for a in (centre, *(b.com for b in bodies.values()),
                  *(b.inertia for b in bodies.values()), *(c for _, c in appendages.values())):
            a.flags.writeable = False
        return cls(params=p, wrist=wrist, centre=centre, bodies=bodies,
                   appendages=appendages)

    # Derived numbers, with one owner each -------------------------------------------
    @cached_property
    def hull_volume(self) -> float:
        """Displaced volume of the hull mesh (m^3)."""
        return float(self.bodies[_names().HULL].mesh.volume)

    @cached_property
    def centre_of_buoyancy(self) -> np.ndarray:
        """Centroid of the hull mesh, hull frame (m)."""
        return np.array(self.bodies[_names().HULL].mesh.center_mass)

    @cached_property
    def displaced_volume(self) -> float:
        """Volume of water the vehicle displaces: the hull's and the appendages' (m^3)."""
        return self.hull_volume + sum(v for v, _ in self.appendages.values())

    @cached_property
    def vehicle_centre_of_buoyancy(self) -> np.ndarray:
        """Centroid of that volume at home, hull frame (m): the point the vehicle's
        centre of gravity is placed below."""
        total = self.hull_volume * self.centre_of_buoyancy
        for v, c in self.appendages.values():
            total = total + v * (self.centre + R_BODY_WRIST @ c)
        return total / self.displaced_volume

    @cached_property
    def total_mass(self) -> float:
        """Mass of the whole vehicle (kg)."""
        return float(sum(b.mass for b in self.bodies.values()))

    def hull_alone(self) -> BodyGeometry:
        """The hull as one rigid body with the whole vehicle's mass, centre of mass and
        inertia about it (wrist, duct and drive frozen at home)."""
        N = _names()
        com = self.centre_of_mass
        inertia = np.zeros((3, 3))
        for name, b in self.bodies.items():
            R = np.eye(3) if name == N.HULL else R_BODY_WRIST
            pos = b.com if name == N.HULL else self.centre + R_BODY_WRIST @ b.com
            r = pos - com
            inertia += R @ b.inertia @ R.T + b.mass * ((r @ r) * np.eye(3) - np.outer(r, r))
        hull = self.bodies[N.HULL]
        return BodyGeometry(N.HULL, hull.mesh, self.total_mass, com, inertia, hull.rgba)

    @cached_property
    def centre_of_mass(self) -> np.ndarray:
        """Centre of mass of the whole vehicle at home, hull frame (m)."""
        N = _names()
        total = np.zeros(3)
        for name, b in self.bodies.items():
            pos = b.com if name == N.HULL else self.centre + R_BODY_WRIST @ b.com
            total += b.mass * pos
        return total / self.total_mass


@lru_cache(maxsize=16)
def _geometry_of(p: VehicleParams) -> VehicleGeometry:
    # A study varies a few parameters over many runs: a small cache holds the recent.
    return VehicleGeometry._build(p)


def _names():
    # Imported lazily: names.py is a leaf module, but geometry must not depend on the
    # MJCF package at import time.
    from auv_mj.model import names

    return names
