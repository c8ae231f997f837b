"""Derived geometry against independent computations: the hull's displaced volume and
centre of buoyancy from the profile by quadrature, the weight budget, the CG."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from auv_mj.physics.hull import hull_profile


def _smooth_profile(p):
    """The hull radius r(x) in closed form (hull frame x), independent of the mesh."""
    h = p.hull
    L, R, a, c, r_s = h.length, h.diameter / 2, h.nose_length, h.tail_length, h.stern_diameter / 2

    def r(x):
        s_from_nose = L / 2 - x
        if s_from_nose <= a:
            return R * max(1 - ((s_from_nose - a) / a) ** 2, 0.0) ** (1 / h.nose_exponent)
        if s_from_nose <= L - c:
            return R
        s = (s_from_nose - (L - c)) / c
        return R - (R - r_s) * (3 * s**2 - 2 * s**3)

    return r


def test_hull_volume_and_centre_of_buoyancy_match_quadrature(params, geometry):
    r = _smooth_profile(params)
    L = params.hull.length
    pts = [L / 2 - params.hull.nose_length, -L / 2 + params.hull.tail_length]
    V = quad(lambda x: np.pi * r(x) ** 2, -L / 2, L / 2, points=pts, limit=200)[0]
    Mx = quad(lambda x: x * np.pi * r(x) ** 2, -L / 2, L / 2, points=pts, limit=200)[0]
    # The mesh is a 72-facet polygonal revolution: its cross-section is smaller than the
    # circle by sin(2pi/72)/(2pi/72) = 0.9987, and the 80-point profile adds chord error
    # near the nose; 0.3 % bounds both.
    assert geometry.hull_volume == pytest.approx(V, rel=3e-3)
    assert geometry.hull_volume < V  # inscribed polygon
    assert geometry.centre_of_buoyancy[0] == pytest.approx(Mx / V, abs=2e-3)
    assert np.allclose(geometry.centre_of_buoyancy[1:], 0.0, atol=1e-9)


def test_profile_is_monotone_in_the_tail_and_blunt_at_the_stern(params):
    prof = hull_profile(params)
    assert prof[0, 1] == pytest.approx(0.0)  # nose tip on the axis
    assert prof[-1, 1] == pytest.approx(params.hull.stern_diameter / 2)
    assert prof[-1, 0] == pytest.approx(-params.hull.length / 2)
    assert np.all(np.diff(prof[:, 0]) < 0)  # nose to stern


def test_weight_budget_is_neutral_and_cg_below_cb(params, geometry):
    """The vehicle weighs buoyancy_ratio times the water it displaces: the hull's and
    what the wrist, duct and drive displace aft of the stern plane (docs/fidelity.md);
    its centre of gravity sits below the centre of that volume."""
    from auv_mj.base.frames import R_BODY_WRIST

    V = geometry.hull_volume + sum(v for v, _ in geometry.appendages.values())
    assert geometry.displaced_volume == pytest.approx(V, rel=1e-14)
    m_total = params.hull.buoyancy_ratio * params.water.density * V
    assert geometry.total_mass == pytest.approx(m_total, rel=1e-12)
    cb = (geometry.hull_volume * geometry.centre_of_buoyancy + sum(
        v * (geometry.centre + R_BODY_WRIST @ c) for v, c in geometry.appendages.values())) / V
    assert np.allclose(geometry.vehicle_centre_of_buoyancy, cb, atol=1e-14)
    expected = cb + np.array([params.hull.cg_forward_of_cb, 0.0, -params.hull.cg_below_cb])
    assert np.allclose(geometry.centre_of_mass, expected, atol=1e-12)


def test_appendage_displacement_is_the_part_aft_of_the_stern_plane(params):
    """The duct, screw and yoke lie wholly aft of the stern plane, the proximal links and
    the shaft wholly inside the hull's envelope; for a cut body the volume behind the
    plane is checked where it is known: a body symmetric about the plane (the Cardan
    cross) has half its volume there. With [hydro] appendage_buoyancy on (the
    default), the weight budget closes on them too."""
    from auv_mj.base.params import with_overrides
    from auv_mj.model import names as N
    from auv_mj.model.geometry import VehicleGeometry

    geometry = VehicleGeometry.from_params(
        with_overrides(params, {"hydro.appendage_buoyancy": True}))
    test_weight_budget_is_neutral_and_cg_below_cb(geometry.params, geometry)
    a, b = geometry.appendages, geometry.bodies
    for name in (N.DUCT, N.SCREW, N.YOKE):
        assert a[name][0] == pytest.approx(float(b[name].mesh.volume), rel=1e-9)
        assert np.allclose(a[name][1], b[name].com, atol=1e-9)
    for name in (*N.WRIST_PROXIMAL, N.SHAFT):
        assert name not in a
    assert a[N.CROSS][0] == pytest.approx(0.5 * float(b[N.CROSS].mesh.volume), rel=1e-9)
    assert 0.0 < a[N.WRIST_PLATFORM][0] < float(b[N.WRIST_PLATFORM].mesh.volume)
    assert sum(v for v, _ in a.values()) / geometry.hull_volume < 0.015


def test_every_part_mass_comes_from_the_parameters(params, geometry):
    from auv_mj.model import names as N

    b = geometry.bodies
    assert b[N.DUCT].mass == params.duct.mass
    assert b[N.SCREW].mass == params.screw.mass
    assert b[N.WRIST_PLATFORM].mass == params.wrist.platform_mass
    for i in range(3):
        assert b[N.WRIST_PROXIMAL[i]].mass == params.wrist.proximal_mass
        assert b[N.WRIST_DISTAL[i]].mass == params.wrist.distal_mass
    assert b[N.SHAFT].mass == params.drive.shaft_mass


def test_meshes_are_closed_solids(geometry):
    for name, body in geometry.bodies.items():
        assert body.mesh.volume > 0, name
        assert np.all(np.linalg.eigvalsh(body.inertia) > 0), name
    assert geometry.bodies["hull"].mesh.is_watertight


def test_spherical_arc_lies_on_its_sphere_and_spans_its_axes():
    from auv_mj.model.geometry import _spherical_arc

    a = np.array([0.0, 0.0, 1.0])
    b = np.array([np.sin(0.8), 0.0, np.cos(0.8)])
    radius, width, thickness = 0.1, 0.02, 0.008
    mesh = _spherical_arc(a, b, radius, width, thickness)
    r = np.linalg.norm(mesh.vertices, axis=1)
    # Band vertices sit at radius +- thickness/2, displaced by +-width/2 along the
    # normal of the arc's plane.
    assert r.min() >= radius - thickness / 2 - 1e-12
    assert r.max() <= np.hypot(radius + thickness / 2, width / 2) + 1e-12
    # The band spans exactly the great-circle arc from a to b (projected on its plane).
    planar = mesh.vertices.copy()
    planar[:, 1] = 0.0
    angles = np.arctan2(planar[:, 0], planar[:, 2])
    assert angles.min() == pytest.approx(0.0, abs=1e-12)
    assert angles.max() == pytest.approx(0.8, abs=1e-12)
    assert mesh.is_watertight and mesh.volume > 0
