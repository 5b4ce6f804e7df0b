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
    return rays / np.linalg.norm(rays, axis=1, keepdims=True)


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
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    to_camera = origin_b - points
    to_camera /= np.linalg.norm(to_camera, axis=1, keepdims=True)
    cos_view = np.sum(normals * to_camera, axis=1)
    return points, cos_view


def ellipsoid_normals(points_body_m, semi_axes_m):
    """Outward unit normals (n, 3) of the ellipsoid at surface points (n, 3)."""
    n = np.asarray(points_body_m, dtype=float) / np.asarray(semi_axes_m, dtype=float) ** 2
    return n / np.linalg.norm(n, axis=-1, keepdims=True)
