"""Synthetic PSP images of the 30 % ellipsoidal model (the demo's raw PSP data).

A tunnel-fixed camera and light look at the model from upstream and to the right; the
model carries a body-fixed paint-brightness pattern, black markers, a clay-filled screw hole
and four seam channels. The surface pressure follows a stand-in C_P field with the paper's
physics: a seam standing about 60 deg from the cross-flow stagnation point trips the
boundary layer and lowers the pressure beside it (weighted like the seam side force,
``sin^4 alpha``). The ray casting here is written independently of ``pipeline.psp``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .reference_model import DIAMETER_M, LENGTH_M, PAINT_P_REF_PA, PAINT_T_REF_K, body_axes_in_tunnel

MODEL_SCALE = 0.30
SEMI_AXES_M = np.array([LENGTH_M / 2, DIAMETER_M / 2, DIAMETER_M / 2]) * MODEL_SCALE
CAMERA: dict[str, float] = {"width_px": 640, "height_px": 512, "fx_px": 1400.0, "fy_px": 1400.0, "cx_px": 320.0, "cy_px": 256.0}
#: Camera centre relative to the model centre, tunnel axes [m]: upstream, to the right, a little above.
CAMERA_POSITION_T = (
    0.36 * np.array([-np.cos(np.radians(50)), np.sin(np.radians(50)), -0.15]) / np.linalg.norm([np.cos(np.radians(50)), np.sin(np.radians(50)), 0.15])
)
MARKER_RADIUS_M = 0.0011
CLAY_CENTRE_BETA_DEG, CLAY_X_M = 135.0, 0.006
CLAY_HALF_AXES_M = (0.0045, 0.0028)  # along x_b, around the girth


def paint_a(t_k):
    """Stand-in A(T) of reference-model.md."""
    return 0.20 + 0.0030 * (np.asarray(t_k) - PAINT_T_REF_K)


def paint_b(t_k):
    """Stand-in B(T) of reference-model.md."""
    return 0.80 + 0.0020 * (np.asarray(t_k) - PAINT_T_REF_K)


def intensity_ratio_to_ref(p_pa, t_k):
    """``I / I_ref`` of the stand-in paint at pressure [Pa] and temperature [K]."""
    return 1.0 / (paint_a(t_k) + paint_b(t_k) * np.asarray(p_pa) / PAINT_P_REF_PA)


def _wrap180(deg):
    return 180.0 - np.mod(180.0 - deg, 360.0)


def surface_cp(points_b, alpha_deg, sigma_deg, seamed=True):
    """The stand-in C_P at body-axis surface points (n, 3) of the PSP model.

    Attached flow ``1 - 2 sin^2 psi`` (psi from the stagnation point along the normal),
    a separated wake near -0.45, and for a seamed model a suction bump beside each seam
    that stands about 60 deg from the cross-flow stagnation point.
    """
    a, s = np.radians(alpha_deg), np.radians(sigma_deg)
    d = np.array([np.cos(a), np.sin(a) * np.sin(s), np.sin(a) * np.cos(s)])  # air comes from d
    n = points_b / SEMI_AXES_M**2
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    cos_psi = np.clip(n @ d, -1, 1)
    psi = np.degrees(np.arccos(cos_psi))
    attached = 1.0 - 2.0 * np.sin(np.radians(psi)) ** 2
    wake = -0.45
    blend = 1.0 / (1.0 + np.exp(-(psi - 88.0) / 4.0))
    cp = (1 - blend) * attached + blend * wake
    if seamed:
        beta = np.degrees(np.arctan2(points_b[:, 2], points_b[:, 1]))
        theta = _wrap180(beta - 90.0 + sigma_deg)  # angle about x_b from the cross-flow stagnation
        axial = np.clip(1.0 - (points_b[:, 0] / SEMI_AXES_M[0]) ** 2, 0.0, 1.0)
        weight_alpha = np.sin(a) ** 4
        for k in range(4):
            t_k = float(_wrap180(sigma_deg + 90.0 * k))
            trigger = np.exp(-(((abs(t_k) - 60.0) / 15.0) ** 2)) * weight_alpha
            if trigger < 1e-3:
                continue
            centre = np.sign(t_k) * (abs(t_k) + 32.0)
            bump = np.exp(-((_wrap180(theta - centre) / 20.0) ** 2)) * axial**1.5
            cp = cp - 1.7 * trigger * bump
    return cp


def tunnel_to_camera_rotation():
    forward = -CAMERA_POSITION_T / np.linalg.norm(CAMERA_POSITION_T)
    up = np.array([0.0, 0.0, -1.0])
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    return np.vstack([right, down, forward])


def body_to_camera(alpha_deg, sigma_deg, *, motion_rad=(0.0, 0.0, 0.0), shift_m=(0.0, 0.0, 0.0)):
    """True (R, t) body -> camera, with an optional small rigid motion of the model (tunnel axes)."""
    rx, ry, rz = motion_rad
    small = np.array([[1, -rz, ry], [rz, 1, -rx], [-ry, rx, 1]], dtype=float)
    u, _, vt = np.linalg.svd(small)
    small = u @ vt
    r_bt = small @ body_axes_in_tunnel(alpha_deg, sigma_deg)
    r_tc = tunnel_to_camera_rotation()
    r_bc = r_tc @ r_bt
    t = r_tc @ (np.asarray(shift_m, dtype=float) - CAMERA_POSITION_T)
    return r_bc, t


def camera_matrix():
    c = CAMERA
    return np.array([[c["fx_px"], 0, c["cx_px"]], [0, c["fy_px"], c["cy_px"]], [0, 0, 1.0]])


def render_surface(r_bc, t_c):
    """Ray-cast every pixel: body points (h, w, 3) (NaN off the model) and the view cosine."""
    h, w = int(CAMERA["height_px"]), int(CAMERA["width_px"])
    v, u = np.mgrid[0:h, 0:w].astype(float)
    k_inv = np.linalg.inv(camera_matrix())
    rays = np.stack([u, v, np.ones_like(u)], axis=-1) @ k_inv.T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    origin = -r_bc.T @ t_c
    dirs = rays @ r_bc  # camera -> body
    o, d = origin / SEMI_AXES_M, dirs / SEMI_AXES_M
    qa = np.sum(d * d, axis=-1)
    qb = 2 * np.sum(d * o, axis=-1)
    qc = np.sum(o * o) - 1
    disc = qb**2 - 4 * qa * qc
    with np.errstate(invalid="ignore"):
        t = (-qb - np.sqrt(disc)) / (2 * qa)
    hit = (disc > 0) & (t > 0)
    pts = origin + t[..., None] * dirs
    pts[~hit] = np.nan
    n = pts / SEMI_AXES_M**2
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    view = -np.sum(n * dirs, axis=-1)
    return pts, view


def marker_positions(n=48, seed=7):
    """Marker centres on the model (body axes, model scale): a spiral over the surface
    that avoids the seams, the tips and the clay."""
    rng = np.random.default_rng(seed)
    out = []
    golden = np.pi * (3 - np.sqrt(5))
    k = 0
    while len(out) < n and k < 10 * n:
        z = 1 - 2 * (k + 0.5) / (2 * n)
        k += 1
        if abs(z) > 0.82:
            continue
        beta = np.degrees((k * golden) % (2 * np.pi)) + rng.uniform(-4, 4)
        if min(abs(_wrap180(beta - 90 * j)) for j in range(4)) < 9:
            continue
        if abs(_wrap180(beta - CLAY_CENTRE_BETA_DEG)) < 20 and abs(z * SEMI_AXES_M[0] - CLAY_X_M) < 0.012:
            continue
        x = z * SEMI_AXES_M[0]
        ring = np.sqrt(1 - z**2)
        b = np.radians(beta)
        out.append((x, SEMI_AXES_M[1] * ring * np.cos(b), SEMI_AXES_M[2] * ring * np.sin(b)))
    return np.array(out)


def paint_and_reflectance(points_b, markers_b):
    """Body-fixed paint brightness (thickness pattern, seams) and unpainted black features."""
    x, y, z = points_b[..., 0], points_b[..., 1], points_b[..., 2]
    beta = np.degrees(np.arctan2(z, y))
    pattern = 1.0 + 0.06 * np.sin(x / 0.007 + 1.3) * np.cos(np.radians(beta) * 3) + 0.04 * np.sin(np.radians(beta) * 7 + x / 0.011)
    seam_distance = np.min(np.stack([np.abs(_wrap180(beta - 90.0 * j)) for j in range(4)]), axis=0)
    pattern = pattern * (1.0 - 0.08 * np.exp(-((seam_distance / 1.5) ** 2)))
    distance, _ = cKDTree(markers_b).query(points_b.reshape(-1, 3), distance_upper_bound=2 * MARKER_RADIUS_M)
    black = (distance < MARKER_RADIUS_M).reshape(x.shape)
    clay = ((x - CLAY_X_M) / CLAY_HALF_AXES_M[0]) ** 2 + (np.radians(_wrap180(beta - CLAY_CENTRE_BETA_DEG)) * SEMI_AXES_M[1] / CLAY_HALF_AXES_M[1]) ** 2 < 1.0
    return pattern, black | clay


def light_field(points_b, r_bt, view_cos):
    """Tunnel-fixed, non-uniform excitation light times the viewing geometry."""
    p_t = points_b @ r_bt.T
    spatial = 1.0 + 0.10 * p_t[..., 1] / 0.05 - 0.06 * (p_t[..., 2] / 0.05) ** 2 + 0.05 * p_t[..., 0] / 0.05
    return spatial * np.clip(view_cos, 0.0, 1.0) ** 0.8


@dataclass(frozen=True)
class PspCondition:
    """One demo condition (reference-model.md)."""

    id: str
    alpha_deg: float
    sigma_deg: float
    surface: str = "seamed"


DEMO_CONDITIONS = (
    PspCondition("a90_ellipsoid", 90.0, 60.0, "ellipsoid"),
    PspCondition("a90_s00", 90.0, 0.0),
    PspCondition("a90_s30", 90.0, 30.0),
    PspCondition("a90_s60", 90.0, 60.0),
    PspCondition("a00_s60", 0.0, 60.0),
    PspCondition("a30_s60", 30.0, 60.0),
    PspCondition("a60_s60", 60.0, 60.0),
)


@dataclass(frozen=True)
class PspDemoSettings:
    """Acquisition of the demo PSP conditions (50 m/s on the 30 % model)."""

    conditions: tuple = DEMO_CONDITIONS
    dark_frames: int = 4
    frames: int = 16
    speed_mps: float = 50.0
    p_static_pa: float = 100_950.0
    p_wind_off_pa: float = 101_320.0
    t_wind_off_k: float = 293.40
    temperature_rise_k: float = 0.70
    light_drift: float = 0.004
    full_well_e: float = 40_000.0
    read_noise_counts: float = 6.0
    dark_level_counts: float = 100.0
    taps: int = 8
    seed: int = 20261214


def _frames(rng, signal_e, n, settings, dark_pattern):
    frames = []
    for _ in range(n):
        shot = rng.standard_normal(signal_e.shape, dtype=np.float32) * np.sqrt(np.maximum(signal_e, 0.0))
        counts = settings.dark_level_counts + dark_pattern + signal_e + shot
        counts += settings.read_noise_counts * rng.standard_normal(signal_e.shape, dtype=np.float32)
        frames.append(np.clip(np.rint(counts), 0, 65535).astype(np.uint16))
    return frames


def _pressure_field(points, cond, settings, q_pa):
    ok = np.isfinite(points[..., 0])
    cp = np.full(ok.shape, np.nan)
    cp[ok] = surface_cp(points[ok], cond.alpha_deg, cond.sigma_deg, seamed=cond.surface == "seamed")
    return cp, settings.p_static_pa + cp * q_pa


def render_condition(cond: PspCondition, settings: PspDemoSettings, markers_b, rng):
    """Images and truth of one condition.

    Returns
    -------
    dict
        ``dark``, ``off``, ``on`` (lists of uint16 frames), ``cp_truth`` (h, w) in the
        wind-off frame (NaN off the model), ``meta`` (the meta.toml mapping), ``pose_off``,
        ``pose_on`` (true (R, t)).
    """
    h, w = int(CAMERA["height_px"]), int(CAMERA["width_px"])
    rho = settings.p_static_pa / (287.05 * 293.0)
    q_pa = 0.5 * rho * settings.speed_mps**2
    t_off = settings.t_wind_off_k
    t_on = t_off + settings.temperature_rise_k
    r_off, t_vec_off = body_to_camera(cond.alpha_deg, cond.sigma_deg)
    motion = rng.normal(0.0, 0.0005, 3)  # rotation [rad]; the shift below moves the image ~1 px
    shift = rng.normal(0.0, 0.00025, 3)
    r_on, t_vec_on = body_to_camera(cond.alpha_deg, cond.sigma_deg, motion_rad=motion, shift_m=shift)
    dark_pattern = rng.normal(0.0, 4.0, (h, w))
    background = 250.0 + 60.0 * np.exp(-(((np.arange(w)[None, :] - 200.0) / 300.0) ** 2)) * np.ones((h, 1))

    def exposure(r_bc, t_c, pressure_fn, temperature, light_scale):
        pts, view = render_surface(r_bc, t_c)
        ok = np.isfinite(pts[..., 0])
        safe = np.where(ok[..., None], pts, 0.0)
        pattern, black = paint_and_reflectance(safe, markers_b)
        r_bt = tunnel_to_camera_rotation().T @ r_bc
        light = light_field(safe, r_bt, view)
        pressure = pressure_fn(pts)
        emission = settings.full_well_e * light_scale * light * pattern * intensity_ratio_to_ref(pressure, temperature)
        emission = np.where(black, 0.03 * settings.full_well_e * light, emission)
        return np.where(ok, emission, background), pts, view

    off_signal, pts_off, view_off = exposure(r_off, t_vec_off, lambda p: np.full(p.shape[:-1], settings.p_wind_off_pa), t_off, 1.0)
    cp_truth, _ = _pressure_field(pts_off, cond, settings, q_pa)
    on_signal, _, _ = exposure(r_on, t_vec_on, lambda p: _pressure_field(p, cond, settings, q_pa)[1], t_on, 1.0 + settings.light_drift)
    # Pressure taps: body-fixed ports where the model is seen squarely, away from markers.
    candidates = np.argwhere(np.isfinite(pts_off[..., 0]) & (view_off > 0.55))
    taps: list[tuple[float, float, float]] = []
    for _ in range(400):
        if len(taps) >= settings.taps or candidates.size == 0:
            break
        y, x = candidates[rng.integers(len(candidates))]
        p_b = pts_off[y, x]
        if np.min(np.linalg.norm(markers_b - p_b, axis=1)) < 4 * MARKER_RADIUS_M:
            continue
        if any(np.hypot(x - tx, y - ty) < 25 for tx, ty, _ in taps):
            continue
        p_tap = settings.p_static_pa + surface_cp(p_b[None, :], cond.alpha_deg, cond.sigma_deg, cond.surface == "seamed")[0] * q_pa
        taps.append((float(x), float(y), float(p_tap + rng.normal(0.0, 2.0))))
    for tx, ty, _ in taps:  # the port is a tiny unpainted hole
        yy, xx = np.ogrid[:h, :w]
        hole = (xx - tx) ** 2 + (yy - ty) ** 2 <= 1.2**2
        off_signal[hole] *= 0.2
    if taps:
        # The same holes, carried with the model into the wind-on image.
        from_off = np.array([pts_off[int(ty), int(tx)] for tx, ty, _ in taps])
        uv = (camera_matrix() @ (r_on @ from_off.T + t_vec_on[:, None])).T
        for u, v in uv[:, :2] / uv[:, 2:]:
            yy, xx = np.ogrid[:h, :w]
            on_signal[(xx - u) ** 2 + (yy - v) ** 2 <= 1.2**2] *= 0.2
    import cv2

    rvec_true = cv2.Rodrigues(r_off)[0].ravel()
    nominal = cv2.Rodrigues(cv2.Rodrigues(rng.normal(0.0, 0.004, 3))[0] @ r_off)[0].ravel()
    meta = {
        "format": "rugby-psp-condition/1",
        "alpha_deg": cond.alpha_deg,
        "sigma_deg": cond.sigma_deg,
        "surface": cond.surface,
        "speed_mps": settings.speed_mps,
        "p_static_pa": settings.p_static_pa,
        "q_pa": round(float(q_pa), 3),
        "p_wind_off_pa": settings.p_wind_off_pa,
        "t_surface_wind_off_k": round(t_off + float(rng.normal(0, 0.02)), 3),
        "t_surface_wind_on_k": round(t_on + float(rng.normal(0, 0.02)), 3),
        "exposure_s": 0.05,
        "camera_pose": {
            "rvec": [round(float(v), 5) for v in nominal],
            "tvec_m": [round(float(v), 5) for v in t_vec_off + rng.normal(0.0, 0.001, 3)],
        },
        "taps": [{"name": f"T{k + 1}", "x_px": round(x, 2), "y_px": round(y, 2), "p_pa": round(p, 2)} for k, (x, y, p) in enumerate(taps)],
    }
    return {
        "dark": _frames(rng, np.zeros((h, w)), settings.dark_frames, settings, dark_pattern),
        "off": _frames(rng, off_signal, settings.frames, settings, dark_pattern),
        "on": _frames(rng, on_signal, settings.frames, settings, dark_pattern),
        "cp_truth": cp_truth,
        "meta": meta,
        "pose_off": (rvec_true, t_vec_off),
        "pose_on": (cv2.Rodrigues(r_on)[0].ravel(), t_vec_on),
    }


def paint_calibration_rows(rng, noise=0.0005, i_ref=40_000.0):
    """Calibration-chamber rows ``(temperature_k, pressure_pa, intensity)`` of the stand-in paint."""
    rows = []
    for t in (283.15, 288.15, 293.15, 298.15, 303.15):
        for p in (60_000.0, 70_000.0, 80_000.0, 90_000.0, 101_325.0, 110_000.0, 120_000.0):
            rows.append((t, p, i_ref * float(intensity_ratio_to_ref(p, t)) * (1 + rng.normal(0.0, noise))))
    return rows
