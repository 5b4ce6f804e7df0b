"""Camera geometry round trips and marker matching."""

import cv2
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pipeline.psp.geometry import Pose, intersect_ellipsoid, project_points, silhouette_box
from pipeline.psp.markers import match_markers

K = np.array([[1400.0, 0, 320.0], [0, 1400.0, 256.0], [0, 0, 1]])
AXES = np.array([0.045, 0.0285, 0.0285])


@settings(max_examples=40, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-1.2, 1.2), st.floats(-np.pi, np.pi), st.floats(0.25, 0.6))
def test_project_then_intersect_returns_the_surface_point(a, b, c, distance):
    rvec = cv2.Rodrigues(cv2.Rodrigues(np.array([a, 0.0, 0.0]))[0] @ cv2.Rodrigues(np.array([0.0, b, c]))[0])[0].ravel()
    pose = Pose(rvec, np.array([0.0, 0.0, distance]))
    rng = np.random.default_rng(20261214)
    directions = rng.normal(size=(200, 3))
    points = directions / np.linalg.norm(directions / AXES, axis=1, keepdims=True)
    px = project_points(points, pose, K)
    back, cos_view = intersect_ellipsoid(px, pose, K, AXES)
    front = cos_view > 0.05  # not grazing: the intersection is well conditioned
    # A point on the near side is where its own ray first meets the model.
    r = pose.rotation
    centre_b = -r.T @ pose.tvec_m
    facing = np.sum((points / AXES**2) * (centre_b - points), axis=1) > 0
    seen = front & facing
    assert seen.sum() > 20
    np.testing.assert_allclose(back[seen], points[seen], atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(st.floats(-30, 30), st.floats(-30, 30))
def test_match_markers_finds_a_common_shift(dx, dy):
    rng = np.random.default_rng(7)
    projected = rng.uniform(0, 600, (25, 2))
    projected = projected[np.all(np.linalg.norm(projected[:, None] - projected[None], axis=2) + np.eye(25) * 1e3 > 40, axis=1)]
    order = rng.permutation(len(projected))
    detected = projected[order] + [dx, dy] + rng.normal(0, 0.2, (len(projected), 2))
    pairs, shift = match_markers(detected, projected, gate_px=3.0, search_px=40.0)
    assert len(pairs) == len(projected)
    assert np.all(order[pairs[:, 0]] == pairs[:, 1])
    np.testing.assert_allclose(shift, [dx, dy], atol=1.0)


@settings(max_examples=30, deadline=None)
@given(
    st.floats(-np.pi, np.pi),
    st.floats(-1.2, 1.2),
    st.floats(-np.pi, np.pi),
    st.floats(0.12, 0.6),
    st.floats(-0.03, 0.03),
    st.floats(-0.03, 0.03),
    st.floats(-0.3, 0.3),
)
def test_every_pixel_that_sees_the_model_is_inside_its_silhouette_box(a, b, c, distance, x, y, k1):
    # The registration casts rays only inside silhouette_box: no pixel outside may hit,
    # whatever the pose and the lens distortion (k1 barrel or pincushion).
    rvec = cv2.Rodrigues(cv2.Rodrigues(np.array([a, 0.0, 0.0]))[0] @ cv2.Rodrigues(np.array([0.0, b, c]))[0])[0].ravel()
    pose = Pose(rvec, np.array([x, y, distance]))
    distortion = np.array([k1, 0.0, 0.0, 0.0, 0.0])
    h, w = 128, 160
    small_k = np.array([[280.0, 0, 80.0], [0, 280.0, 64.0], [0, 0, 1]])
    yy, xx = np.mgrid[0:h, 0:w]
    points, _ = intersect_ellipsoid(np.column_stack([xx.ravel(), yy.ravel()]).astype(float), pose, small_k, AXES, distortion)
    hit = np.isfinite(points[:, 0]).reshape(h, w)
    row0, row1, col0, col1 = silhouette_box(pose, small_k, AXES, (h, w), distortion)
    inside = np.zeros((h, w), dtype=bool)
    inside[row0:row1, col0:col1] = True
    assert not np.any(hit & ~inside)
