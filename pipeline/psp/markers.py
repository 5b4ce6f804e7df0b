"""Black fiducial markers: detection with sub-pixel centroids, correspondence, camera pose."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .geometry import Pose, ellipsoid_normals, project_points


@dataclass(frozen=True)
class DarkFeatures:
    """Unpainted dark features of an image.

    ``centroids`` (n, 2) [px, (x, y)] of the marker-sized ones; ``dark_mask`` (h, w) bool
    of every dark feature (markers, clay, tap holes); ``model_region`` (h, w) bool.
    """

    centroids: np.ndarray
    areas: np.ndarray
    dark_mask: np.ndarray
    model_region: np.ndarray


def _disk(radius):
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def find_dark_features(image, *, min_area_px=12, max_area_px=400, contrast=0.5, closing_radius_px=12) -> DarkFeatures:
    """Find the black markers on the painted model.

    The model region is the bright part of the image with its holes filled; a pixel is dark
    when it is below ``1 - contrast`` of the grey-level closing (the image with small dark
    features filled in). Components of marker size give intensity-weighted centroids.

    Parameters
    ----------
    image : (h, w) ndarray
        Dark-subtracted mean image (float).
    min_area_px, max_area_px : int
        Component areas taken as markers. [px]
    contrast : float
        Darkness threshold relative to the local paint brightness. [1]
    closing_radius_px : int
        Radius of the closing; larger than a marker. [px]
    """
    img = np.asarray(image, dtype=np.float32)
    bright = np.percentile(img, 99.5)
    lit = (img > 0.25 * bright).astype(np.uint8)
    filled = lit.copy()
    contours, _ = cv2.findContours(lit, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    region = cv2.erode(filled, _disk(3)).astype(bool)
    closed = cv2.morphologyEx(img, cv2.MORPH_CLOSE, _disk(closing_radius_px))
    with np.errstate(divide="ignore", invalid="ignore"):
        darkness = np.where(closed > 0, 1.0 - img / closed, 0.0)
    dark = (darkness > contrast) & region
    n, labels, stats, _ = cv2.connectedComponentsWithStats(dark.astype(np.uint8), connectivity=8)
    centroids, areas = [], []
    for k in range(1, n):
        area = stats[k, cv2.CC_STAT_AREA]
        w, h = stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT]
        if not (min_area_px <= area <= max_area_px) or max(w, h) > 3 * min(w, h):
            continue
        x0, y0 = stats[k, cv2.CC_STAT_LEFT] - 2, stats[k, cv2.CC_STAT_TOP] - 2
        x1, y1 = x0 + w + 4, y0 + h + 4
        if x0 < 0 or y0 < 0 or x1 > img.shape[1] or y1 > img.shape[0]:
            continue
        patch = np.clip(darkness[y0:y1, x0:x1], 0.0, None)
        patch = np.where(cv2.dilate((labels[y0:y1, x0:x1] == k).astype(np.uint8), _disk(1)) > 0, patch, 0.0)
        yy, xx = np.mgrid[y0:y1, x0:x1]
        weight = patch.sum()
        centroids.append(((xx * patch).sum() / weight, (yy * patch).sum() / weight))
        areas.append(area)
    dark_all = cv2.dilate((darkness > 0.25).astype(np.uint8) * region.astype(np.uint8), _disk(2)).astype(bool)
    return DarkFeatures(np.array(centroids).reshape(-1, 2), np.array(areas), dark_all, region)


def visible_markers(markers_b, pose: Pose, semi_axes_m, *, min_cos=0.3):
    """Which markers face the camera (normal . direction to camera > ``min_cos``)."""
    r = pose.rotation
    centre_b = -r.T @ np.asarray(pose.tvec_m, dtype=float)
    normals = ellipsoid_normals(markers_b, semi_axes_m)
    to_camera = centre_b - markers_b
    to_camera /= np.linalg.norm(to_camera, axis=1, keepdims=True)
    return np.sum(normals * to_camera, axis=1) > min_cos


def match_markers(detected_px, projected_px, *, gate_px, search_px=0.0, bin_px=3.0):
    """Pair detected and projected markers, one to one.

    With ``search_px`` > 0 the common image shift of a roughly known pose is found first by
    voting over all detected-minus-projected offsets within ``search_px``.

    Returns
    -------
    pairs : (m, 2) int ndarray
        ``(detected index, projected index)``.
    shift : (2,) ndarray
        The shift applied to the projections. [px]
    """
    det = np.asarray(detected_px, dtype=float).reshape(-1, 2)
    proj = np.asarray(projected_px, dtype=float).reshape(-1, 2)
    shift = np.zeros(2)
    if det.size == 0 or proj.size == 0:
        return np.zeros((0, 2), dtype=int), shift
    if search_px > 0:
        offsets = (det[:, None, :] - proj[None, :, :]).reshape(-1, 2)
        offsets = offsets[np.all(np.abs(offsets) <= search_px, axis=1)]
        if offsets.size:
            edges = np.arange(-search_px, search_px + bin_px, bin_px)
            hist, ex, ey = np.histogram2d(offsets[:, 0], offsets[:, 1], bins=[edges, edges])
            hist = cv2.GaussianBlur(hist.astype(np.float32), (3, 3), 0)
            ix, iy = np.unravel_index(np.argmax(hist), hist.shape)
            guess = np.array([(ex[ix] + ex[ix + 1]) / 2, (ey[iy] + ey[iy + 1]) / 2])
            near = offsets[np.linalg.norm(offsets - guess, axis=1) < 2 * bin_px]
            shift = near.mean(axis=0) if near.size else guess
    dist = np.linalg.norm(det[:, None, :] - (proj[None, :, :] + shift), axis=2)
    pairs = []
    used_d, used_p = set(), set()
    for flat in np.argsort(dist, axis=None):
        i, j = np.unravel_index(flat, dist.shape)
        if dist[i, j] > gate_px:
            break
        if i in used_d or j in used_p:
            continue
        pairs.append((i, j))
        used_d.add(i)
        used_p.add(j)
    return np.array(pairs, dtype=int).reshape(-1, 2), shift


@dataclass(frozen=True)
class PoseFit:
    """A refined pose and how well it explains the markers."""

    pose: Pose
    marker_ids: np.ndarray  # indices into markers.csv
    detected_px: np.ndarray  # (m, 2)
    residual_px: np.ndarray  # (m, 2) detected - reprojected
    rms_px: float


class PoseError(ValueError):
    """Too few markers for a pose, or a pose that does not fit them."""


def refine_pose(detected_px, markers_b, guess: Pose, camera_matrix, distortion, semi_axes_m, *, search_px=40.0, min_markers=6):
    """Match markers to their projections under a guessed pose and refine it with solvePnP.

    Two passes: a coarse match after a voted image shift, then a tight re-match under the
    first refined pose.
    """
    visible = np.flatnonzero(visible_markers(markers_b, guess, semi_axes_m))
    pose = guess
    gates = ((8.0, search_px), (2.5, 0.0))
    pairs = np.zeros((0, 2), dtype=int)
    for gate, search in gates:
        projected = project_points(markers_b[visible], pose, camera_matrix, distortion)
        pairs, _ = match_markers(detected_px, projected, gate_px=gate, search_px=search)
        if len(pairs) < min_markers:
            raise PoseError(f"only {len(pairs)} markers matched (of {len(detected_px)} found); a pose needs {min_markers}")
        obj = markers_b[visible[pairs[:, 1]]].astype(np.float64)
        img = np.asarray(detected_px, dtype=np.float64)[pairs[:, 0]]
        ok, rvec, tvec = cv2.solvePnP(
            obj,
            img,
            camera_matrix,
            np.asarray(distortion, float),
            rvec=np.asarray(pose.rvec, float).reshape(3, 1).copy(),
            tvec=np.asarray(pose.tvec_m, float).reshape(3, 1).copy(),
            useExtrinsicGuess=True,
            flags=cv2.SOLVEPNP_ITERATIVE,
        )
        if not ok:
            raise PoseError("solvePnP failed")
        pose = Pose(rvec.ravel(), tvec.ravel())
    ids = visible[pairs[:, 1]]
    img = np.asarray(detected_px, dtype=float)[pairs[:, 0]]
    residual = img - project_points(markers_b[ids], pose, camera_matrix, distortion)
    return PoseFit(pose, ids, img, residual, float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))))
