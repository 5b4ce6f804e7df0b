"""Configuration in one place: campaign, balance calibration, reduction parameters, kicks.

Every TOML mapping the pipeline reads becomes a frozen dataclass here, validated once.
The functions take already-parsed mappings (``io`` opens the files) and raise
:class:`~pipeline.errors.ConfigError` or :class:`~pipeline.errors.RawDataError` with
one-line reasons.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import ConfigError, RawDataError

CAMPAIGN_FORMAT = "rugby-tunnel-campaign/1"
CALIBRATION_FORMAT = "rugby-balance-calibration/1"
BALANCE_LOG_FORMAT = "rugby-balance-log/1"

#: Gas constant of dry air [J/(kg K)] (raw-format.md).
R_DRY_AIR_J_KG_K = 287.05
#: Sutherland's law for air: reference viscosity [Pa s], temperature [K], constant [K].
SUTHERLAND_MU0_PA_S = 1.716e-5
SUTHERLAND_T0_K = 273.15
SUTHERLAND_S_K = 110.4


# --------------------------------------------------------------------------- helpers
def _require(mapping: Mapping, key: str, where, kind=None):
    if key not in mapping:
        raise RawDataError(where, f"missing key '{key}'")
    value = mapping[key]
    if kind is not None and not isinstance(value, kind):
        raise RawDataError(where, f"key '{key}' has the wrong type ({type(value).__name__})")
    return value


def _positive_float(mapping: Mapping, key: str, where) -> float:
    value = _number(mapping, key, where)
    if value <= 0:
        raise RawDataError(where, f"'{key}' must be a positive number, got {value!r}")
    return value


_MISSING = object()


def _number(mapping: Mapping, key: str, where, *, default=_MISSING, low=-math.inf, high=math.inf, integer=False, label=None) -> float:
    """A finite number (not a bool, not a string) within [low, high]; ``default`` if absent."""
    label = label or key
    if key not in mapping:
        if default is _MISSING:
            raise RawDataError(where, f"missing key '{label}'")
        return default
    value = mapping[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RawDataError(where, f"'{label}' must be a number, got {value!r}")
    if integer and not float(value).is_integer():
        raise RawDataError(where, f"'{label}' must be a whole number, got {value!r}")
    if not math.isfinite(value) or not low <= value <= high:
        raise RawDataError(where, f"'{label}' = {value!r} is outside [{low:g}, {high:g}]")
    return int(value) if integer else float(value)


def _vector(mapping: Mapping, key: str, where, *, lengths: tuple[int, ...], default=_MISSING, label=None) -> np.ndarray:
    """A list of finite numbers of one of ``lengths``; ``default`` if absent."""
    label = label or key
    if key not in mapping:
        if default is _MISSING:
            raise RawDataError(where, f"missing key '{label}'")
        return np.asarray(default, dtype=float)
    value = mapping[key]
    if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
        raise RawDataError(where, f"'{label}' must be a list of numbers")
    if len(value) not in lengths:
        raise RawDataError(where, f"'{label}' has {len(value)} numbers, expected {' or '.join(map(str, lengths))}")
    array = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(array)):
        raise RawDataError(where, f"'{label}' holds non-finite numbers")
    return array


def _table(mapping: Mapping, key: str, where, *, required=False) -> Mapping:
    if key not in mapping:
        if required:
            raise RawDataError(where, f"missing table [{key}]")
        return {}
    value = mapping[key]
    if not isinstance(value, dict):
        raise RawDataError(where, f"'{key}' must be a table")
    return value


def _matrix(mapping: Mapping, key: str, shape: tuple[int, int], where) -> np.ndarray:
    raw = _require(mapping, key, where, list)
    if any(not isinstance(row, list) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in row) for row in raw):
        raise RawDataError(where, f"'{key}' must be a list of rows of numbers")
    try:
        array = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise RawDataError(where, f"'{key}' is not a numeric matrix (rows of unequal length?)") from None
    if array.shape != shape:
        raise RawDataError(where, f"'{key}' has shape {array.shape}, expected {shape}")
    if not np.all(np.isfinite(array)):
        raise RawDataError(where, f"'{key}' holds non-finite numbers")
    return array


# --------------------------------------------------------------------------- campaign
@dataclass(frozen=True)
class ModelConfig:
    """The full-size ball on the balance (SI units)."""

    name: str
    length_m: float
    diameter_m: float
    reference_area_m2: float
    reference_length_m: float
    mass_kg: float
    inertia_longitudinal_kg_m2: float
    inertia_transverse_kg_m2: float


@dataclass(frozen=True)
class CameraConfig:
    """Pinhole camera, OpenCV convention."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0, 0, 1.0]])


@dataclass(frozen=True)
class PspConfig:
    model_scale: float
    reference_pressure_pa: float
    reference_temperature_k: float
    camera: CameraConfig


@dataclass(frozen=True)
class CampaignConfig:
    name: str
    model: ModelConfig
    test_section: str
    nozzle_width_m: float
    nozzle_height_m: float
    psp: PspConfig | None = None


def campaign_from_mapping(doc: Mapping[str, Any], where) -> CampaignConfig:
    """Validate a parsed ``campaign.toml``."""
    if doc.get("format") != CAMPAIGN_FORMAT:
        raise RawDataError(where, f"format is {doc.get('format')!r}, expected {CAMPAIGN_FORMAT!r}")
    model = _require(doc, "model", where, dict)
    model_cfg = ModelConfig(
        name=str(model.get("name", "rugby ball")),
        length_m=_positive_float(model, "length_m", where),
        diameter_m=_positive_float(model, "diameter_m", where),
        reference_area_m2=_positive_float(model, "reference_area_m2", where),
        reference_length_m=_positive_float(model, "reference_length_m", where),
        mass_kg=_positive_float(model, "mass_kg", where),
        inertia_longitudinal_kg_m2=_positive_float(model, "inertia_longitudinal_kg_m2", where),
        inertia_transverse_kg_m2=_positive_float(model, "inertia_transverse_kg_m2", where),
    )
    tunnel = _table(doc, "tunnel", where)
    test_section = tunnel.get("test_section", "open-jet")
    if test_section not in ("open-jet", "closed"):
        raise RawDataError(where, f'\'tunnel.test_section\' must be "open-jet" or "closed", got {test_section!r}')
    nozzle = {k: _number(tunnel, k, where, default=math.nan, low=1e-3, high=1e3, label=f"tunnel.{k}") for k in ("nozzle_width_m", "nozzle_height_m")}
    psp_cfg = None
    if "psp" in doc:
        psp = _require(doc, "psp", where, dict)
        cam = _require(psp, "camera", where, dict)
        # OpenCV takes 4, 5, 8, 12 or 14 distortion coefficients.
        distortion = tuple(_vector(cam, "distortion", where, lengths=(4, 5, 8, 12, 14), default=[0.0] * 5, label="psp.camera.distortion").tolist())
        psp_cfg = PspConfig(
            model_scale=_positive_float(psp, "model_scale", where),
            reference_pressure_pa=_positive_float(psp, "reference_pressure_pa", where),
            reference_temperature_k=_positive_float(psp, "reference_temperature_k", where),
            camera=CameraConfig(
                width_px=int(_number(cam, "width_px", where, low=8, high=65536, integer=True, label="psp.camera.width_px")),
                height_px=int(_number(cam, "height_px", where, low=8, high=65536, integer=True, label="psp.camera.height_px")),
                fx_px=_positive_float(cam, "fx_px", where),
                fy_px=_positive_float(cam, "fy_px", where),
                cx_px=_number(cam, "cx_px", where, label="psp.camera.cx_px"),
                cy_px=_number(cam, "cy_px", where, label="psp.camera.cy_px"),
                distortion=distortion,
            ),
        )
    return CampaignConfig(
        name=str(doc.get("name", "campaign")),
        model=model_cfg,
        test_section=test_section,
        nozzle_width_m=nozzle["nozzle_width_m"],
        nozzle_height_m=nozzle["nozzle_height_m"],
        psp=psp_cfg,
    )


# --------------------------------------------------------------------------- balance
CALIBRATION_FORMS = ("forward", "inverse", "fit")


@dataclass(frozen=True)
class BalanceCalibration:
    """A six-component balance calibration in one of the three forms of raw-format.md.

    ``form`` is ``"forward"`` (AIAA R-091: ``c1`` (6, 6) [mV/V per N or N m], ``c2``
    (6, 21) [mV/V per product of loads], loads found by iteration), ``"inverse"`` (``k1``
    (6, 6) [N or N m per mV/V], ``k2`` (6, 21) [per product of outputs], loads evaluated
    directly) or ``"fit"`` (``loadings``: the rig's loading schedule beside the file, to be
    fitted by :func:`pipeline.balance.calibration_fit.fit_forward_calibration`, which
    returns a forward calibration). ``capacity`` (6,) rated |load| [N, N m],
    ``model_centre_m`` (3,) balance moment centre to ball centre in tunnel axes [m],
    ``misalignment_deg`` (roll, pitch, yaw) [deg]. ``fit`` holds the fit's summary when
    this forward calibration was fitted.
    """

    channels: tuple[str, ...]
    loads: tuple[str, ...]
    capacity: np.ndarray
    max_iterations: int
    tolerance: float
    model_centre_m: np.ndarray
    misalignment_deg: tuple[float, float, float]
    form: str = "forward"
    c1: np.ndarray | None = None
    c2: np.ndarray | None = None
    k1: np.ndarray | None = None
    k2: np.ndarray | None = None
    loadings: str | None = None
    fit: Mapping[str, Any] | None = None

    def __hash__(self):  # arrays are not hashable; identity is enough
        return id(self)


def _invertible(matrix: np.ndarray, key: str, where) -> np.ndarray:
    if abs(np.linalg.det(matrix)) < 1e-300 or np.linalg.cond(matrix) > 1e12:
        raise RawDataError(where, f"{key} is singular")
    return matrix


def calibration_from_mapping(doc: Mapping[str, Any], where) -> BalanceCalibration:
    """Validate a parsed ``balance/calibration.toml`` (any of the three forms)."""
    if doc.get("format") != CALIBRATION_FORMAT:
        raise RawDataError(where, f"format is {doc.get('format')!r}, expected {CALIBRATION_FORMAT!r}")
    form = doc.get("form", "forward")
    if form not in CALIBRATION_FORMS:
        raise RawDataError(where, f"form {form!r} is not one of {', '.join(CALIBRATION_FORMS)}")
    channels = tuple(_require(doc, "channels", where, list))
    loads = tuple(_require(doc, "loads", where, list))
    if len(channels) != 6 or len(loads) != 6 or not all(isinstance(v, str) for v in channels + loads):
        raise RawDataError(where, "'channels' and 'loads' must name six entries each (strings)")
    if doc.get("output_unit", "mV/V") != "mV/V":
        raise RawDataError(where, f"output_unit {doc.get('output_unit')!r} is not 'mV/V'")
    matrices: dict[str, Any] = {}
    if form == "forward":
        matrices["c1"] = _invertible(_matrix(doc, "C1", (6, 6), where), "C1", where)
        matrices["c2"] = _matrix(doc, "C2", (6, 21), where)
    elif form == "inverse":
        matrices["k1"] = _invertible(_matrix(doc, "K1", (6, 6), where), "K1", where)
        matrices["k2"] = _matrix(doc, "K2", (6, 21), where) if "K2" in doc else np.zeros((6, 21))
    else:
        name = doc.get("loadings", "loadings.csv")
        if not isinstance(name, str) or not name or "/" in name or "\\" in name:
            raise RawDataError(where, "'loadings' must name a file beside calibration.toml")
        matrices["loadings"] = name
    capacity = _vector(doc, "capacity", where, lengths=(6,))
    if np.any(capacity <= 0):
        raise RawDataError(where, "'capacity' must be six positive numbers")
    max_iterations = _number(doc, "max_iterations", where, default=50, low=1, high=10_000, integer=True)
    tolerance = _number(doc, "tolerance", where, default=1e-9, low=1e-300, high=1.0)
    geometry = _table(doc, "geometry", where)
    centre = _vector(geometry, "model_centre_m", where, lengths=(3,), default=[0.0, 0.0, 0.0], label="geometry.model_centre_m")
    if np.any(np.abs(centre) > 10.0):
        raise RawDataError(where, "'geometry.model_centre_m' is more than 10 m from the balance")
    mis = _table(geometry, "misalignment_deg", where)
    unknown = set(mis) - {"roll", "pitch", "yaw"}
    if unknown:
        raise RawDataError(where, f"'geometry.misalignment_deg' has unknown keys {sorted(unknown)} (roll, pitch, yaw)")
    misalignment = tuple(_number(mis, k, where, default=0.0, low=-45.0, high=45.0, label=f"geometry.misalignment_deg.{k}") for k in ("roll", "pitch", "yaw"))
    return BalanceCalibration(
        channels=channels,
        loads=loads,
        capacity=capacity,
        max_iterations=int(max_iterations),
        tolerance=tolerance,
        model_centre_m=centre,
        misalignment_deg=misalignment,  # type: ignore[arg-type]
        form=form,
        **matrices,
    )


def calibration_document(calibration: BalanceCalibration) -> dict[str, Any]:
    """A calibration as the mapping of ``calibration.toml`` (forward or inverse form)."""
    roll, pitch, yaw = calibration.misalignment_deg
    doc: dict[str, Any] = {
        "format": CALIBRATION_FORMAT,
        "form": calibration.form,
        "channels": list(calibration.channels),
        "loads": list(calibration.loads),
        "output_unit": "mV/V",
    }
    if calibration.form == "forward":
        doc.update({"C1": np.asarray(calibration.c1).tolist(), "C2": np.asarray(calibration.c2).tolist()})
    elif calibration.form == "inverse":
        doc.update({"K1": np.asarray(calibration.k1).tolist(), "K2": np.asarray(calibration.k2).tolist()})
    else:
        doc["loadings"] = calibration.loadings
    doc.update(
        {
            "capacity": calibration.capacity.tolist(),
            "max_iterations": calibration.max_iterations,
            "tolerance": calibration.tolerance,
            "geometry": {"model_centre_m": calibration.model_centre_m.tolist(), "misalignment_deg": {"roll": roll, "pitch": pitch, "yaw": yaw}},
        }
    )
    if calibration.fit is not None:
        doc["fit"] = dict(calibration.fit)
    return doc


@dataclass(frozen=True)
class CalibrationFitParameters:
    """Thresholds of the calibration fit's math-model selection (README: "Calibration").

    Attributes
    ----------
    vif_limit : float
        A second-order term whose variance inflation factor exceeds this is nearly a
        combination of the other terms: the schedule cannot separate it, so it is dropped.
        Ulbrich and Volden's recommended limit for balance math models is 10. [1]
    min_regressor_fraction : float
        A term whose regressor's RMS over the fit points is below this fraction of the
        largest product of capacities is not exercised by the schedule (zero). [1]
    t_limit : float
        A second-order term whose |t| (coefficient over its standard error) is below this
        does not contribute significantly and is dropped, least significant first. [1]
    outlier_mvv : float
        A load point whose output residual exceeds this is flagged as an outlier (kept in
        the fit, reported): NASA's default of 2.5 micro-V/V. [mV/V]
    """

    vif_limit: float = 10.0
    min_regressor_fraction: float = 1e-6
    t_limit: float = 3.0
    outlier_mvv: float = 2.5e-3

    def as_dict(self) -> dict[str, Any]:
        return {"vif_limit": self.vif_limit, "min_regressor_fraction": self.min_regressor_fraction, "t_limit": self.t_limit, "outlier_mvv": self.outlier_mvv}


@dataclass(frozen=True)
class ReductionParameters:
    """Tunable choices of the balance reduction, recorded in every product.

    Attributes
    ----------
    spike_threshold : float
        A sample is a spike when it departs from the cubic prediction of its neighbours by
        more than this many robust standard deviations (1.4826 MAD) of that departure.
    spike_window : int
        Neighbourhood in which only the largest departure may be a spike [samples].
    batch_count : int
        Number of batches for the batch-means standard error of a record.
    attitude_decimals : int
        Attitudes are grouped onto the table grid after rounding to this many decimals [deg].
    """

    spike_threshold: float = 8.0
    spike_window: int = 5
    batch_count: int = 20
    attitude_decimals: int = 3

    def as_dict(self) -> dict[str, Any]:
        return {
            "spike_threshold": self.spike_threshold,
            "spike_window": self.spike_window,
            "batch_count": self.batch_count,
            "attitude_decimals": self.attitude_decimals,
        }


# --------------------------------------------------------------------------- kicks
@dataclass(frozen=True)
class KickInitial:
    position_m: tuple[float, float, float] = (50.0, 35.0, -0.5)
    speed_mps: float = 25.0
    elevation_deg: float = 70.0
    azimuth_deg: float = 0.0
    spin_rev_s: float = 0.5
    spin_elevation_deg: float = 80.0
    spin_azimuth_deg: float = 0.0
    yaw_deg: float = 0.0
    pitch_deg: float = 70.0
    roll_deg: float = 0.0


@dataclass(frozen=True)
class BallProperties:
    mass_kg: float = 0.42
    inertia_longitudinal_kg_m2: float = 0.0026
    inertia_transverse_kg_m2: float = 0.0033


@dataclass(frozen=True)
class AirProperties:
    density_kg_m3: float = 1.205
    gravity_mps2: float = 9.80665
    wind_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SimulationSettings:
    """Integrator settings (an extension of the kick file: ``[simulation]``)."""

    max_time_s: float = 30.0
    method: str = "RK45"
    rtol: float = 1e-6
    atol: float = 1e-6
    output_rate_hz: float = 200.0
    side_force: bool = True


@dataclass(frozen=True)
class SweepSettings:
    """The spin-rate x initial-roll sweep about a kick (an extension: ``[sweep]``).

    The defaults span the paper's claim (Sect. 5): slow to fast spin, every 30 deg of roll.
    """

    spins_rev_s: tuple[float, ...] = (0.1, 0.15, 0.25, 0.35, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0)
    rolls_deg: tuple[float, ...] = tuple(float(r) for r in range(0, 360, 30))


@dataclass(frozen=True)
class SpreadSettings:
    """One standard deviation of each initial value of a kick (interfaces.md ``[spread]``).

    Angles in degrees, speed in m/s, spin in rev/s, the wind components in m/s (field
    axes); 0 where absent.
    """

    speed_mps: float = 0.0
    elevation_deg: float = 0.0
    azimuth_deg: float = 0.0
    spin_rev_s: float = 0.0
    spin_elevation_deg: float = 0.0
    spin_azimuth_deg: float = 0.0
    yaw_deg: float = 0.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    wind_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def is_zero(self) -> bool:
        return not any(getattr(self, f) for f in self.__dataclass_fields__ if f != "wind_mps") and not any(self.wind_mps)


@dataclass(frozen=True)
class DispersionSettings:
    """The Monte Carlo of a kick (interfaces.md ``[dispersion]``).

    ``spin_study_samples`` (an extension) is the samples drawn at each spin rate of
    ``[sweep]`` for the lateral-deviation-against-spin figure, with and without C_Y.
    """

    samples: int = 2000
    seed: int = 1
    table_errors: bool = True
    spin_study_samples: int = 200


@dataclass(frozen=True)
class KickConfig:
    """A punted kick (interfaces.md); every default is the paper's Fig. 10 example."""

    name: str = "paper-fig10"
    initial: KickInitial = KickInitial()
    ball: BallProperties = BallProperties()
    air: AirProperties = AirProperties()
    simulation: SimulationSettings = SimulationSettings()
    sweep: SweepSettings = SweepSettings()
    spread: SpreadSettings = SpreadSettings()
    dispersion: DispersionSettings = DispersionSettings()


#: Allowed range of every numeric kick key (inclusive), for a one-line error outside it.
_KICK_RANGES = {
    "speed_mps": (0.0, 80.0),
    "elevation_deg": (-90.0, 90.0),
    "azimuth_deg": (-360.0, 360.0),
    "spin_rev_s": (0.0, 50.0),
    "spin_elevation_deg": (-90.0, 90.0),
    "spin_azimuth_deg": (-360.0, 360.0),
    "yaw_deg": (-360.0, 360.0),
    "pitch_deg": (-90.0, 90.0),
    "roll_deg": (-360.0, 360.0),
    "mass_kg": (1e-3, 10.0),
    "inertia_longitudinal_kg_m2": (1e-6, 1.0),
    "inertia_transverse_kg_m2": (1e-6, 1.0),
    "density_kg_m3": (0.0, 5.0),
    "gravity_mps2": (0.0, 30.0),
    "max_time_s": (0.01, 600.0),
    "rtol": (1e-14, 1e-2),
    "atol": (1e-14, 1e-2),
    "output_rate_hz": (1.0, 10000.0),
}


_KICK_CHOICES = {"method": ("RK45", "DOP853", "Radau", "LSODA")}


def _section(cls, mapping: Mapping, section: str, where):
    if not isinstance(mapping, Mapping):
        raise ConfigError(where, f"[{section}] must be a table")
    defaults = cls()
    values = {}
    known = {f for f in cls.__dataclass_fields__}
    for key, value in mapping.items():
        if key not in known:
            raise ConfigError(where, f"unknown key '{key}' in [{section}] (known: {', '.join(sorted(known))})")
        default = getattr(defaults, key)
        if isinstance(default, str):
            if value not in _KICK_CHOICES.get(key, ()):
                raise ConfigError(where, f"'{section}.{key}' must be one of {', '.join(_KICK_CHOICES[key])}")
            values[key] = value
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(where, f"'{section}.{key}' must be true or false")
            values[key] = value
        elif isinstance(default, tuple):
            if not isinstance(value, list) or len(value) != len(default):
                raise ConfigError(where, f"'{section}.{key}' must be a list of {len(default)} numbers")
            try:
                vec = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise ConfigError(where, f"'{section}.{key}' must be a list of numbers") from None
            if not all(math.isfinite(v) for v in vec):
                raise ConfigError(where, f"'{section}.{key}' holds a non-finite number")
            values[key] = vec
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(where, f"'{section}.{key}' must be a number")
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(where, f"'{section}.{key}' is not finite")
            low, high = _KICK_RANGES.get(key, (-math.inf, math.inf))
            if not low <= value <= high:
                raise ConfigError(where, f"'{section}.{key}' = {value:g} is outside [{low:g}, {high:g}]")
            values[key] = value
    return cls(**{**{f: getattr(defaults, f) for f in known}, **values})


def _sweep(mapping, where) -> SweepSettings:
    if not isinstance(mapping, Mapping):
        raise ConfigError(where, "[sweep] must be a table")
    values = {}
    limits = {"spins_rev_s": _KICK_RANGES["spin_rev_s"], "rolls_deg": _KICK_RANGES["roll_deg"]}
    for key, value in mapping.items():
        if key not in limits:
            raise ConfigError(where, f"unknown key '{key}' in [sweep] (known: {', '.join(limits)})")
        if not isinstance(value, list) or not value or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ConfigError(where, f"'sweep.{key}' must be a non-empty list of numbers")
        low, high = limits[key]
        if not all(math.isfinite(v) and low <= v <= high for v in value):
            raise ConfigError(where, f"'sweep.{key}' holds a value outside [{low:g}, {high:g}]")
        values[key] = tuple(float(v) for v in value)
    return SweepSettings(**values)


def _spread(mapping, where) -> SpreadSettings:
    if not isinstance(mapping, Mapping):
        raise ConfigError(where, "[spread] must be a table")
    known = SpreadSettings.__dataclass_fields__
    values: dict[str, Any] = {}
    for key, value in mapping.items():
        if key not in known:
            raise ConfigError(where, f"unknown key '{key}' in [spread] (known: {', '.join(known)})")
        if key == "wind_mps":
            if not isinstance(value, list) or len(value) != 3 or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
                raise ConfigError(where, "'spread.wind_mps' must be a list of 3 numbers")
            vec = tuple(float(v) for v in value)
            if not all(math.isfinite(v) and 0.0 <= v <= 50.0 for v in vec):
                raise ConfigError(where, "'spread.wind_mps' holds a value outside [0, 50]")
            values[key] = vec
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(where, f"'spread.{key}' must be a number")
        if not (math.isfinite(value) and 0.0 <= value <= 360.0):
            raise ConfigError(where, f"'spread.{key}' = {value!r} is outside [0, 360] (a standard deviation)")
        values[key] = float(value)
    return SpreadSettings(**values)


def _dispersion(mapping, where) -> DispersionSettings:
    if not isinstance(mapping, Mapping):
        raise ConfigError(where, "[dispersion] must be a table")
    known = DispersionSettings.__dataclass_fields__
    values: dict[str, Any] = {}
    for key, value in mapping.items():
        if key not in known:
            raise ConfigError(where, f"unknown key '{key}' in [dispersion] (known: {', '.join(known)})")
        if key == "table_errors":
            if not isinstance(value, bool):
                raise ConfigError(where, "'dispersion.table_errors' must be true or false")
        elif isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(where, f"'dispersion.{key}' must be a whole number")
        elif key == "seed" and not 0 <= value < 2**63:
            raise ConfigError(where, "'dispersion.seed' must be a non-negative whole number")
        elif key != "seed" and not 1 <= value <= 1_000_000:
            raise ConfigError(where, f"'dispersion.{key}' = {value} is outside [1, 1000000]")
        values[key] = value
    return DispersionSettings(**values)


def kick_from_mapping(doc: Mapping[str, Any], where=None) -> KickConfig:
    """Validate a parsed kick file; missing keys take the paper's Fig. 10 values."""
    sections = {"initial": KickInitial, "ball": BallProperties, "air": AirProperties, "simulation": SimulationSettings}
    for key in doc:
        if key in ("sweep", "spread", "dispersion"):
            continue
        if key != "name" and key not in sections:
            raise ConfigError(where, f"unknown key '{key}' (known: name, {', '.join(sections)}, sweep, spread, dispersion)")
    name = doc.get("name", KickConfig.name)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\") or name.startswith("."):
        raise ConfigError(where, "'name' must be a plain file name")
    parts = {key: _section(cls, doc.get(key, {}), key, where) for key, cls in sections.items()}
    parts["sweep"] = _sweep(doc.get("sweep", {}), where)
    parts["spread"] = _spread(doc.get("spread", {}), where)
    parts["dispersion"] = _dispersion(doc.get("dispersion", {}), where)
    ball = parts["ball"]
    if ball.inertia_longitudinal_kg_m2 > 2 * ball.inertia_transverse_kg_m2:
        raise ConfigError(where, "inertias violate the triangle inequality (I_L > 2 I_T)")
    return KickConfig(name=name, **parts)


#: Columns of a ``--kicks`` table (interfaces.md "Many kicks") and the kick key each is.
KICK_COLUMNS = {
    "x_m": ("initial", "position_m", 0),
    "y_m": ("initial", "position_m", 1),
    "z_m": ("initial", "position_m", 2),
    **{
        key: ("initial", key, None)
        for key in ("speed_mps", "elevation_deg", "azimuth_deg", "spin_rev_s", "spin_elevation_deg", "spin_azimuth_deg", "yaw_deg", "pitch_deg", "roll_deg")
    },
    **{key: ("ball", key, None) for key in ("mass_kg", "inertia_longitudinal_kg_m2", "inertia_transverse_kg_m2")},
    "density_kg_m3": ("air", "density_kg_m3", None),
    "gravity_mps2": ("air", "gravity_mps2", None),
    "wind_x_mps": ("air", "wind_mps", 0),
    "wind_y_mps": ("air", "wind_mps", 1),
    "wind_z_mps": ("air", "wind_mps", 2),
}


@dataclass(frozen=True)
class KickTable:
    """The rows of a ``--kicks`` table, validated.

    Attributes
    ----------
    names : tuple of str
        One per row (``kick-<row>`` where the table has no ``name`` column).
    columns : dict of str to (n,) ndarray
        The numeric columns given (NaN in a row that is not valid).
    valid : (n,) ndarray of bool
    problems : tuple of str
        One line per invalid row, naming the row and the reason.
    """

    names: tuple[str, ...]
    columns: dict
    valid: np.ndarray
    problems: tuple[str, ...]


def kick_table_from_rows(header, rows, where) -> KickTable:
    """Validate a ``--kicks`` table: header names, then every cell of every row.

    An unknown or repeated column stops the table (``ConfigError``); a bad cell makes its
    row invalid, with one line, and the other rows stand.
    """
    header = [h.strip() for h in header]
    unknown = [h for h in header if h != "name" and h not in KICK_COLUMNS]
    if unknown:
        raise ConfigError(where, f"unknown column '{unknown[0]}' (known: name, {', '.join(KICK_COLUMNS)})")
    if len(set(header)) != len(header):
        raise ConfigError(where, "a column is named twice")
    if not rows:
        raise ConfigError(where, "holds no kicks (a header and no rows)")
    numeric = [h for h in header if h != "name"]
    n = len(rows)
    columns = {h: np.full(n, np.nan) for h in numeric}
    valid = np.ones(n, dtype=bool)
    names, problems = [], []
    for k, row in enumerate(rows):
        label = f"row {k + 2}"  # the header is line 1
        cells = dict(zip(header, (c.strip() for c in row)))
        name = cells.get("name") or f"kick-{k + 1}"
        names.append(name)
        reason = None
        if len(row) != len(header):
            reason = f"has {len(row)} cells, the header {len(header)}"
        for key in numeric:
            if reason:
                break
            text = cells[key]
            try:
                value = float(text)
            except ValueError:
                reason = f"'{key}' = '{text}' is not a number"
                break
            kick_key = KICK_COLUMNS[key][1]
            low, high = _KICK_RANGES.get(kick_key, (-math.inf, math.inf))
            if not math.isfinite(value) or not low <= value <= high:
                reason = f"'{key}' = {text} is outside [{low:g}, {high:g}]"
                break
            columns[key][k] = value
        if reason is None:
            i_l = columns["inertia_longitudinal_kg_m2"][k] if "inertia_longitudinal_kg_m2" in columns else BallProperties.inertia_longitudinal_kg_m2
            i_t = columns["inertia_transverse_kg_m2"][k] if "inertia_transverse_kg_m2" in columns else BallProperties.inertia_transverse_kg_m2
            if i_l > 2 * i_t:
                reason = "inertias violate the triangle inequality (I_L > 2 I_T)"
        if reason is not None:
            valid[k] = False
            for column in columns.values():
                column[k] = np.nan
            problems.append(f"{where}: {label} ({name}): {reason}")
    return KickTable(tuple(names), columns, valid, tuple(problems))


@dataclass(frozen=True)
class PspParameters:
    """Tunable choices of the PSP reduction, recorded in every product.

    Attributes
    ----------
    min_markers : int
        Matched markers a pose needs.
    registration_limit_px : float
        A condition whose registration RMS exceeds this is rejected. [px]
    marker_area_px : tuple of int
        Component areas taken as markers (min, max). [px]
    min_cos_view : float
        Pixels seen more obliquely than this (silhouette edges) are masked. [1]
    saturation_counts : int
        A pixel that reached this in any wind-off or wind-on frame is masked. [count]
    dark_fraction : float
        Pixels dimmer than this fraction of the model's median wind-off signal are masked.
    calibration_degree : int
        Degree of the A(T), B(T) polynomials.
    """

    min_markers: int = 6
    registration_limit_px: float = 1.0
    marker_area_px: tuple[int, int] = (12, 400)
    min_cos_view: float = 0.35
    saturation_counts: int = 65000
    dark_fraction: float = 0.1
    calibration_degree: int = 2

    def as_dict(self) -> dict[str, Any]:
        return {
            "min_markers": self.min_markers,
            "registration_limit_px": self.registration_limit_px,
            "marker_area_px": list(self.marker_area_px),
            "min_cos_view": self.min_cos_view,
            "saturation_counts": self.saturation_counts,
            "dark_fraction": self.dark_fraction,
            "calibration_degree": self.calibration_degree,
        }


# --------------------------------------------------------------------------- import maps
IMPORT_MAP_FORMAT = "rugby-import-map/1"
IMPORT_SOURCES = ("tdms", "lvm", "csv")
BRIDGE_UNITS = ("V", "mV/V", "counts")
#: Run attributes of raw-format.md the map may say where to find, and whether numeric.
RUN_ATTRIBUTES = {
    "run_id": False,
    "kind": False,
    "alpha_deg": True,
    "sigma_deg": True,
    "start_utc": False,
    "wind_off_run": False,
    "p_atm_pa": True,
    "t_air_k": True,
    "speed_nominal_mps": True,
    "sample_rate_hz": True,
}


@dataclass(frozen=True)
class ImportMap:
    """How a lab's acquisition files map onto the canonical log (import.md).

    ``run`` maps each run attribute to a literal (number or string), ``"property:NAME"``,
    ``"filename:REGEX"`` or, for ``sample_rate_hz`` only, ``"channel"``.
    """

    source: str
    channels: tuple[str, ...]
    unit: str
    gain: np.ndarray | None
    excitation_v: float | None
    clip_v: float | None
    adc_bits: int | None
    adc_range_v: float | None
    q_channel: str | None
    q_constant_pa: float | None
    run: Mapping[str, Any]


def import_map_from_mapping(doc: Mapping[str, Any], where) -> ImportMap:
    """Validate a parsed import map."""
    if doc.get("format") != IMPORT_MAP_FORMAT:
        raise ConfigError(where, f"format is {doc.get('format')!r}, expected {IMPORT_MAP_FORMAT!r}")
    source = doc.get("source")
    if source not in IMPORT_SOURCES:
        raise ConfigError(where, f"source {source!r} is not one of {', '.join(IMPORT_SOURCES)}")
    try:
        bridges = _table(doc, "bridges", where, required=True)
        channels = tuple(_require(bridges, "channels", where, list))
        if len(channels) != 6 or not all(isinstance(c, str) and c for c in channels):
            raise ConfigError(where, "'bridges.channels' must name six channels")
        unit = bridges.get("unit", "V")
        if unit not in BRIDGE_UNITS:
            raise ConfigError(where, f"'bridges.unit' {unit!r} is not one of {', '.join(BRIDGE_UNITS)}")
        gain = None
        if "gain" in bridges:
            raw = bridges["gain"]
            gain = (
                _vector(bridges, "gain", where, lengths=(6,), label="bridges.gain")
                if isinstance(raw, list)
                else np.full(6, _number(bridges, "gain", where, label="bridges.gain"))
            )
            if np.any(gain <= 0):
                raise ConfigError(where, "'bridges.gain' must be positive")
        excitation = _number(bridges, "excitation_v", where, default=None, low=1e-3, high=100.0, label="bridges.excitation_v")
        clip = _number(bridges, "clip_v", where, default=None, low=1e-6, high=1e3, label="bridges.clip_v")
        bits = _number(bridges, "adc_bits", where, default=None, low=2, high=32, integer=True, label="bridges.adc_bits")
        adc_range = _number(bridges, "adc_range_v", where, default=None, low=1e-6, high=1e3, label="bridges.adc_range_v")
        if unit == "V" and (gain is None or excitation is None):
            raise ConfigError(where, 'unit "V" needs bridges.gain and bridges.excitation_v')
        if unit == "counts" and None in (gain, excitation, bits, adc_range):
            raise ConfigError(where, 'unit "counts" needs bridges.gain, excitation_v, adc_bits and adc_range_v')
        if clip is not None and (gain is None or excitation is None):
            raise ConfigError(where, "bridges.clip_v needs bridges.gain and bridges.excitation_v (to turn volts into mV/V)")
        pressure = _table(doc, "dynamic_pressure", where, required=True)
        q_channel = pressure.get("channel")
        q_constant = _number(pressure, "constant_pa", where, default=None, low=0.0, high=1e6, label="dynamic_pressure.constant_pa")
        if (q_channel is None) == (q_constant is None) or (q_channel is not None and not isinstance(q_channel, str)):
            raise ConfigError(where, "[dynamic_pressure] needs a channel (string) or constant_pa, not both")
    except RawDataError as exc:  # the shared validators speak of raw data; a map is configuration
        raise ConfigError(where, exc.reason) from None
    run = _table(doc, "run", where) if "run" in doc else {}
    unknown = set(run) - set(RUN_ATTRIBUTES)
    if unknown:
        raise ConfigError(where, f"[run] has unknown keys {sorted(unknown)} (known: {', '.join(RUN_ATTRIBUTES)})")
    for key, spec in run.items():
        if isinstance(spec, bool) or not isinstance(spec, (int, float, str)):
            raise ConfigError(where, f'\'run.{key}\' must be a number, a string, "property:NAME" or "filename:REGEX"')
        if spec == "channel" and key != "sample_rate_hz":
            raise ConfigError(where, f"'run.{key}' = \"channel\" is only for sample_rate_hz")
        if isinstance(spec, str) and spec.startswith("filename:"):
            import re

            try:
                re.compile(spec[len("filename:") :])
            except re.error as exc:
                raise ConfigError(where, f"'run.{key}': bad regular expression ({exc})") from None
    for key in ("run_id", "kind", "start_utc", "sample_rate_hz"):
        if key not in run:
            raise ConfigError(where, f"[run] must say where to find '{key}'")
    return ImportMap(source, channels, unit, gain, excitation, clip, None if bits is None else int(bits), adc_range, q_channel, q_constant, dict(run))
