"""Registration of the wind-on image onto the wind-off frame, in 3-D through the model."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import Pose, intersect_ellipsoid, project_points, silhouette_box


@dataclass(frozen=True)
class Registration:
    """Wind-on mapped onto the wind-off pixels.

    ``registered`` (h, w) wind-on image sampled at each wind-off pixel's body point;
    ``body_points`` (h, w, 3) [m] and ``cos_view`` (h, w) from the wind-off pose (NaN off
    the model); ``displacement_px`` (h, w, 2) wind-on minus wind-off pixel position.
    """

    registered: np.ndarray
    body_points: np.ndarray
    cos_view: np.ndarray
    displacement_px: np.ndarray


def register_wind_on(on_image, pose_off: Pose, pose_on: Pose, camera_matrix, distortion, semi_axes_m) -> Registration:
    """Resample the wind-on image at the wind-off frame's pixels through the ellipsoid.

    Each wind-off pixel's ray meets the model at a body point; that point is projected
    through the wind-on pose and the wind-on image is interpolated there (bicubic: the seam channels and paint pattern are only a few pixels wide).
    """
    h, w = on_image.shape
    # Rays only from the pixels that can see the model (silhouette_box); the rest miss.
    row0, row1, col0, col1 = silhouette_box(pose_off, camera_matrix, semi_axes_m, (h, w), distortion)
    box = (slice(row0, row1), slice(col0, col1))
    yy, xx = np.mgrid[box]
    pixels = np.column_stack([xx.ravel(), yy.ravel()]).astype(float)
    points_box, cos_box = intersect_ellipsoid(pixels, pose_off, camera_matrix, semi_axes_m, distortion)
    hit_box = np.isfinite(points_box[:, 0])
    target = np.full((len(pixels), 2), np.nan)
    target[hit_box] = project_points(points_box[hit_box], pose_on, camera_matrix, distortion)
    shape_box = (row1 - row0, col1 - col0)
    points = np.full((h, w, 3), np.nan)
    points[box] = points_box.reshape(*shape_box, 3)
    cos_view = np.full((h, w), np.nan)
    cos_view[box] = cos_box.reshape(shape_box)
    hit = np.zeros((h, w), dtype=bool)
    hit[box] = hit_box.reshape(shape_box)
    map_x = np.full((h, w), -1.0, dtype=np.float32)
    map_y = np.full((h, w), -1.0, dtype=np.float32)
    map_x[box] = np.where(hit_box, target[:, 0], -1).reshape(shape_box)
    map_y[box] = np.where(hit_box, target[:, 1], -1).reshape(shape_box)
    registered = cv2.remap(np.asarray(on_image, dtype=np.float32), map_x, map_y, cv2.INTER_CUBIC, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    registered = np.where(hit, registered.astype(np.float64), np.nan)
    displacement = np.full((h, w, 2), np.nan)
    displacement[box] = (target - pixels).reshape(*shape_box, 2)
    return Registration(registered, points, cos_view, displacement)


def registration_residuals(on_px, off_px, pose_on: Pose, pose_off: Pose, camera_matrix, distortion, semi_axes_m):
    """Where detected wind-on markers land in the wind-off frame, minus where they were seen.

    Parameters
    ----------
    on_px, off_px : (m, 2) array_like
        The same markers' centroids in the wind-on and wind-off images. [px]

    Returns
    -------
    (m, 2) ndarray [px]
    """
    points, _ = intersect_ellipsoid(np.asarray(on_px, dtype=float), pose_on, camera_matrix, semi_axes_m, distortion)
    mapped = np.full_like(points[:, :2], np.nan)
    ok = np.isfinite(points[:, 0])
    mapped[ok] = project_points(points[ok], pose_off, camera_matrix, distortion)
    return mapped - np.asarray(off_px, dtype=float)
