"""Each force alone on a case with a known answer, and relaxation."""

import numpy as np
import pytest

from fauna_nb import contours as fc
from fauna_nb.contours.contour import self_crossings

H, W = 80, 100


def ridge(x0=50.0, sigma=2.0):
    """Edge image: a vertical Gaussian ridge centred at x = x0 (pixel centres at c + 0.5)."""
    x = np.arange(W) + 0.5
    row = np.exp(-0.5 * ((x - x0) / sigma) ** 2)
    return np.tile(row, (H, 1)).astype(np.float32)


ONLY = dict(length=0.0, angle=0.0, edge=0.0, hue=0.0, gravity=0.0)


def only(**kw):
    return fc.Forces(**{**ONLY, **kw})


# ------------------------------------------------------------------ length
def test_length_absolute_spring_exact():
    rest = fc.rest_shape([[0, 0], [10, 0]])
    F = fc.length_force([[0.0, 0.0], [12.0, 0.0]], rest, mode="absolute", weight=0.5)
    np.testing.assert_allclose(F, [[1.0, 0.0], [-1.0, 0.0]])  # 0.5 * (12 - 10)


def test_length_relative_allows_uniform_scaling():
    p = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 20.0], [0.0, 30.0]])
    rest = fc.rest_shape(p)
    grown = 1.5 * p
    np.testing.assert_allclose(fc.length_force(grown, rest, mode="relative"), 0, atol=1e-12)
    assert np.abs(fc.length_force(grown, rest, mode="absolute")).max() > 1
    # relaxing a non-uniform stretch with length alone restores the proportions
    bent = p.copy()
    bent[1] = [16.0, 0.0]
    field = fc.prepare_field(np.zeros((H, W), np.float32))
    out, it, res = fc.relax(bent, field, forces=only(length=0.3), rest=rest, tol=1e-6,
                         max_iter=2000)
    L = np.linalg.norm(np.diff(out, axis=0), axis=1)
    np.testing.assert_allclose(L / L.sum(), rest.lengths[:3] / rest.lengths[:3].sum(),
                               atol=1e-4)
    assert res < 1e-6 and it < 2000


# ------------------------------------------------------------------ angle
def test_angle_restoring_torque_exact():
    rest = fc.rest_shape([[0, 0], [10, 0], [20, 0]])  # straight: exterior angle 0
    d = 1.0
    F = fc.angle_force([[0, 0], [10, d], [20, 0]], rest, weight=1.0)
    l2 = 100 + d * d
    # gradient of w Lbar^2 (1 - cos theta) / 4 with Lbar = 10, sin theta = -20 d / l2
    np.testing.assert_allclose(F[1], [0.0, -10000 * d / l2**2], rtol=1e-12)
    np.testing.assert_allclose(F.sum(axis=0), 0, atol=1e-12)  # pure torques: no net force
    r = np.array([[0, 0], [10, d], [20, 0]]) - [10, d]
    torque = (r[:, 0] * F[:, 1] - r[:, 1] * F[:, 0]).sum()
    assert abs(torque) < 1e-12


def test_angle_alone_restores_the_shape():
    ref = np.array([[0, 0], [10, 0], [17, 7], [17, 17], [10, 24.0]]) + 20
    rest = fc.rest_shape(ref)
    bent = ref.copy()
    bent[2] += [3.0, -2.0]
    field = fc.prepare_field(np.zeros((H, W), np.float32))
    out, _, _ = fc.relax(bent, field, forces=only(angle=0.3), rest=rest, tol=1e-7, max_iter=5000)
    r2 = fc.rest_shape(out)
    np.testing.assert_allclose(np.arctan2(r2.sin, r2.cos), np.arctan2(rest.sin, rest.cos),
                               atol=1e-4)


# ------------------------------------------------------------------ edge
def test_field_uses_pixel_centre_convention():
    gx = np.tile(np.arange(W, dtype=np.float32), (H, 1))  # gx[r, c] = c
    field = fc.ForceField.from_gradient(gx, np.zeros_like(gx))
    F = fc.edge_force([[20.5, 10.0], [33.25, 40.5]], field)
    np.testing.assert_allclose(F[:, 0], [20.0, 32.75])  # bilinear: value = x - 0.5


def test_edge_force_points_to_ridge_and_relax_lands_on_it():
    field = fc.prepare_field(ridge(50.0), sigma=0)
    F = fc.edge_force([[46.0, 40.0], [54.0, 40.0]], field)
    assert F[0, 0] > 0 and F[1, 0] < 0
    line = np.column_stack([np.full(6, 46.0), np.linspace(10, 70, 6)])
    for sampling in ("points", "edges"):
        f = only(edge=3.0, edge_sampling=sampling)
        out, it, res = fc.relax(line, field, forces=f, tol=1e-4, max_iter=500)
        np.testing.assert_allclose(out[:, 0], 50.0, atol=0.02)
        if sampling == "points":  # normal only: no sliding along the edge
            np.testing.assert_allclose(out[:, 1], line[:, 1], atol=1e-9)


def test_edge_sampling_along_edges_distributes_to_end_points():
    field = fc.prepare_field(ridge(50.0), sigma=0)
    seg = [[47.0, 10.0], [47.0, 30.0]]  # gradient constant along this vertical edge
    at_points = fc.edge_force(seg, field, sampling="points")
    along = fc.edge_force(seg, field, sampling="edges")
    np.testing.assert_allclose(along, 0.5 * at_points, rtol=1e-6)  # (1 - t, t) shares


def test_occluded_points_get_no_image_force():
    field = fc.prepare_field(ridge(50.0), sigma=0)
    line = np.column_stack([np.full(5, 47.0), np.linspace(10, 70, 5)])
    occ = np.array([False, False, True, False, False])
    F = fc.edge_force(line, field, occluded=occ)
    assert np.all(F[2] == 0) and np.all(F[~occ, 0] > 0)
    # relaxed with internal forces, the occluded point still follows its neighbours
    out, _, _ = fc.relax(line, field, forces=fc.Forces(), occluded=occ, max_iter=500)
    assert abs(out[2, 0] - 50.0) < 0.5


# ------------------------------------------------------------------ hue
def test_hue_force_finds_reference_hue_across_the_wrap():
    x = np.arange(W) + 0.5
    hue = np.tile((0.8 + 0.01 * x) % 1.0, (H, 1)).astype(np.float32)  # wraps at x = 20
    field = fc.prepare_field(np.zeros((H, W), np.float32), hue=hue, sigma=0)
    target = np.array([[22.0, 30.0], [60.0, 30.0]])
    ref = fc.sample_hue(field, target)
    np.testing.assert_allclose(ref, [(0.8 + 0.22) % 1, (0.8 + 0.6) % 1], atol=1e-4)
    start = target + [[-6.0, 0.0], [5.0, 0.0]]  # the first crosses the 1 -> 0 wrap
    F = fc.hue_force(start, field, ref, weight=1000.0)
    assert F[0, 0] > 0 and F[1, 0] < 0
    out, _, res = fc.relax(start, field, forces=only(hue=1000.0), ref_hue=ref, tol=1e-5,
                        max_iter=1000)
    np.testing.assert_allclose(out, target, atol=0.02)


# ------------------------------------------------------------------ gravity
def test_gravity_normal_open_contour_falls_down_the_screen():
    line = np.column_stack([np.linspace(10, 60, 6), np.full(6, 20.0)])
    F = fc.gravity_force(line, weight=0.5)
    np.testing.assert_allclose(F, [[0.0, 0.5]] * 6)
    field = fc.prepare_field(np.zeros((H, W), np.float32))
    out, it, _ = fc.relax(line, field, forces=only(gravity=0.5), max_iter=4, tol=0)
    np.testing.assert_allclose(out, line + [0.0, 2.0])
    assert it == 4


@pytest.mark.parametrize("reverse", [False, True])
def test_gravity_normal_closed_contour_shrinks_either_orientation(reverse):
    t = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    circle = np.column_stack([50 + 20 * np.cos(t), 40 + 20 * np.sin(t)])
    if reverse:
        circle = circle[::-1].copy()
    F = fc.gravity_force(circle, closed=True, weight=1.0)
    inward = ([50.0, 40.0] - circle) / 20.0
    np.testing.assert_allclose((F * inward).sum(1), np.cos(np.pi / 16), rtol=1e-9)


def test_gravity_toward_point_settles_on_it():
    p = np.array([[10.0, 10.0], [30.0, 15.0], [25.0, 60.0]])
    F = fc.gravity_force(p, mode="point", point=(40, 40), weight=2.0)
    np.testing.assert_allclose(np.linalg.norm(F, axis=1), 2.0)
    field = fc.prepare_field(np.zeros((H, W), np.float32))
    f = only(gravity=0.5, gravity_mode="point", gravity_point=(40.0, 40.0))
    out, _, res = fc.relax(p, field, forces=f, tol=1e-6, max_iter=500)
    np.testing.assert_allclose(out, [[40.0, 40.0]] * 3, atol=1e-5)


# ------------------------------------------------------------------ relax
def test_relax_reports_iterations_and_residual_per_contour():
    field = fc.prepare_field(ridge(50.0), sigma=0)
    near = np.column_stack([np.full(5, 49.0), np.linspace(10, 70, 5)])
    far = near - [3.0, 0.0]
    r = fc.relax_many([(near, False), (far, False)], field, forces=only(edge=3.0), tol=1e-3)
    assert r.converged.all() and (r.residual < 1e-3).all()
    assert r.iterations[0] < r.iterations[1] <= 200
    r0 = fc.relax_many([(near, False)], field, max_iter=0)
    np.testing.assert_array_equal(r0.points[0], near)
    assert r0.iterations[0] == 0 and r0.residual[0] > 0


@pytest.mark.parametrize(
    ("args", "kwargs", "exc", "match"),
    [
        (([[1.0, 2.0]],), {}, ValueError, "at least 2"),
        (([[1.0, 2.0], [np.nan, 3.0]],), {}, ValueError, "finite"),
        ((np.zeros((3, 3)),), {}, ValueError, "shape"),
        (([[1.0, 2.0], [3, 4]],), {"tol": -1.0}, ValueError, "tol"),
        (([[1.0, 2.0], [3, 4]],), {"max_iter": 1.5}, ValueError, "max_iter"),
        (([[1.0, 2.0], [3, 4]],), {"occluded": [0, 1]}, ValueError, "bool"),
        (([[1.0, 2.0], [3, 4]],), {"forces": only(hue=1.0)}, ValueError, "ref_hues"),
    ],
)
def test_relax_bad_input(args, kwargs, exc, match):
    field = fc.prepare_field(ridge())
    with pytest.raises(exc, match=match):
        fc.relax(*args, field, **kwargs)


def test_bad_forces_and_fields():
    with pytest.raises(ValueError, match="length_mode"):
        fc.Forces(length_mode="elastic")
    with pytest.raises(ValueError, match="gravity_point"):
        fc.Forces(gravity=1.0, gravity_mode="point")
    with pytest.raises(ValueError, match="finite real"):
        fc.Forces(edge=np.nan)
    with pytest.raises(ValueError, match="2-D"):
        fc.prepare_field(np.zeros((10, 10, 3)))
    with pytest.raises(ValueError, match="finite"):
        fc.prepare_field(np.full((10, 10), np.nan))
    with pytest.raises(ValueError, match="hue must have"):
        fc.prepare_field(np.zeros((10, 10)), hue=np.zeros((5, 5)))
    with pytest.raises(TypeError, match="ForceField"):
        fc.relax([[0, 0], [1, 1]], np.zeros((10, 10)))


def test_roi_field_matches_full_field():
    rng = np.random.default_rng(0)
    e = rng.random((H, W)).astype(np.float32)
    full = fc.prepare_field(e, sigma=1.5)
    part = fc.prepare_field(e, sigma=1.5, roi=(20, 10, 70, 60))
    p = rng.uniform([25, 15], [65, 55], (20, 2))
    np.testing.assert_allclose(fc.edge_force(p, part), fc.edge_force(p, full), atol=1e-6)
    assert np.all(fc.edge_force([[5.0, 5.0], [90.0, 70.0]], part) == 0)  # outside the roi


def test_one_patch_per_contour_matches_shared_field():
    field = fc.prepare_field(ridge(50.0), sigma=1.0)
    a = np.column_stack([np.full(5, 47.0), np.linspace(10, 30, 5)])
    b = np.column_stack([np.full(5, 53.0), np.linspace(45, 70, 5)])
    per = fc.prepare_field(ridge(50.0), sigma=1.0, rois=[(30, 0, 70, 40), (35, 35, 80, 80)])
    assert per.n_patches == 2 and per.patch(1)["gx"].shape == (45, 45)
    shared = fc.relax_many([(a, False), (b, False)], field)
    split = fc.relax_many([(a, False), (b, False)], per)
    for p, q in zip(shared.points, split.points, strict=True):
        np.testing.assert_allclose(p, q, atol=1e-5)
    with pytest.raises(ValueError, match="patches"):
        fc.relax_many([(a, False)] * 3, per)


def test_relax_never_returns_a_self_crossing_contour():
    field = fc.prepare_field(np.zeros((200, 200), np.float32), sigma=1.0)
    x = np.linspace(40, 160, 30)
    start = np.column_stack([x, 100 + 15 * np.sin((x - 40) / 10)])  # a wave, simple
    push = only(gravity=1.0, gravity_mode="normal")  # folds the wave's crests over
    folded, _, _ = fc.relax(start, field, forces=push, max_iter=40, tol=0.0, untangle=False)
    assert self_crossings(folded).size  # the scene does make a crossing
    out, _, _ = fc.relax(start, field, forces=push, max_iter=40, tol=0.0)
    assert not self_crossings(out).size
    np.testing.assert_array_equal(out, start)  # the start comes back instead
    res = fc.relax_many([(start, False), (start + [0, 50], False)], field, forces=push,
                     max_iter=40, tol=0.0)
    assert res.untangled.all() and not res.converged.any()
