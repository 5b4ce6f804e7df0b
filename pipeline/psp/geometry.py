"""The PSP model as an ellipsoid seen through a pinhole camera (OpenCV convention)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Pose:
    """Body -> camera transform: ``X_c = R X_b + t`` (``rvec`` is Rodrigues of ``R``)."""

    rvec: np.ndarray
    tvec_m: np.ndarray

    @property
    def rotation(self) -> np.ndarray:
        return cv2.Rodrigues(np.asarray(self.rvec, dtype=float).reshape(3, 1))[0]


def project_points(points_body_m, pose: Pose, camera_matrix, distortion=None):
    """Pixel coordinates (n, 2) [px] of body-axis points (n, 3) [m]."""
    pts = np.asarray(points_body_m, dtype=np.float64).reshape(-1, 1, 3)
    dist = np.zeros(5) if distortion is None else np.asarray(distortion, dtype=float)
    image, _ = cv2.projectPoints(pts, np.asarray(pose.rvec, float), np.asarray(pose.tvec_m, float), camera_matrix, dist)
    return image.reshape(-1, 2)


def pixel_rays(pixels_xy, camera_matrix, distortion=None):
    """Unit viewing rays (n, 3) in camera axes through pixel centres (n, 2)."""
    pts = np.asarray(pixels_xy, dtype=np.float64).reshape(-1, 1, 2)
    dist = np.zeros(5) if distortion is None else np.asarray(distortion, dtype=float)
    normalised = cv2.undistortPoints(pts, camera_matrix, dist).reshape(-1, 2)
    rays = np.column_stack([normalised, np.ones(len(normalised))])
    return rays / _norms(rays)


def intersect_ellipsoid(pixels_xy, pose: Pose, camera_matrix, semi_axes_m, distortion=None):
    """Where each pixel's ray first meets the ellipsoid ``sum (x_i / a_i)^2 = 1``.

    Parameters
    ----------
    pixels_xy : (n, 2) array_like
        Pixel coordinates (column, row). [px]
    pose : Pose
        Body -> camera.
    camera_matrix : (3, 3) array_like
    semi_axes_m : (3,) array_like
        Semi-axes along x_b, y_b, z_b. [m]

    Returns
    -------
    points : (n, 3) ndarray
        Body-axis surface points, NaN where the ray misses. [m]
    cos_view : (n,) ndarray
        Cosine between the outward normal and the direction to the camera (NaN on a miss).
    """
    rays_c = pixel_rays(pixels_xy, camera_matrix, distortion)
    r = pose.rotation
    origin_b = -r.T @ np.asarray(pose.tvec_m, dtype=float)  # camera centre in body axes
    dirs_b = rays_c @ r  # (R^T d)^T = d^T R
    a = np.asarray(semi_axes_m, dtype=float)
    o, d = origin_b / a, dirs_b / a
    qa = np.sum(d * d, axis=1)
    qb = 2.0 * (d @ o)
    qc = o @ o - 1.0
    disc = qb * qb - 4 * qa * qc
    hit = disc > 0
    with np.errstate(invalid="ignore"):
        t = (-qb - np.sqrt(np.where(hit, disc, np.nan))) / (2 * qa)
    hit &= t > 0
    points = origin_b + t[:, None] * dirs_b
    points[~hit] = np.nan
    normals = points / a**2
    normals /= _norms(normals)
    to_camera = origin_b - points
    to_camera /= _norms(to_camera)
    cos_view = np.einsum("ij,ij->i", normals, to_camera)
    return points, cos_view


def _norms(vectors):
    """Euclidean norms (n, 1) of vectors (n, 3): ``np.linalg.norm`` without its overhead."""
    return np.sqrt(np.einsum("ij,ij->i", vectors, vectors))[:, None]


def silhouette_box(pose: Pose, camera_matrix, semi_axes_m, image_shape, distortion=None, *, margin_px=8):
    """The pixel rectangle that holds the model's image: ``(row0, row1, col0, col1)``
    (half-open), or the whole image when the camera is not clear of the model's box.

    The ellipsoid lies inside its bounding box, and the image of a box in front of a pinhole
    camera is the convex hull of its eight projected corners; ``margin_px`` (plus 2 % of
    the image) covers the bending of its edges by lens distortion. Ray casting then skips
    the pixels that cannot see the model (most of the image).
    """
    h, w = image_shape
    a = np.asarray(semi_axes_m, dtype=float)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float) * a
    depth = (corners @ pose.rotation.T + np.asarray(pose.tvec_m, dtype=float))[:, 2]
    if not np.all(depth > 0):
        return 0, h, 0, w
    corner_px = project_points(corners, pose, camera_matrix, distortion)
    if not np.all(np.isfinite(corner_px)):
        return 0, h, 0, w
    pad = margin_px + 0.02 * max(h, w)
    col0, row0 = np.floor(corner_px.min(axis=0) - pad).astype(int)
    col1, row1 = np.ceil(corner_px.max(axis=0) + pad).astype(int) + 1
    return int(max(0, row0)), int(min(h, max(0, row1))), int(max(0, col0)), int(min(w, max(0, col1)))


def ellipsoid_normals(points_body_m, semi_axes_m):
    """Outward unit normals (n, 3) of the ellipsoid at surface points (n, 3)."""
    n = np.asarray(points_body_m, dtype=float) / np.asarray(semi_axes_m, dtype=float) ** 2
    return n / np.linalg.norm(n, axis=-1, keepdims=True)
