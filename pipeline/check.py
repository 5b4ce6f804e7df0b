"""``check``: every problem of a campaign folder in one pass, and what it holds.

It reads every file a reduction would (configuration, calibration and its schedule, every
balance log with its samples, the PSP metadata, every frame, the markers and the paint
calibration), reduces nothing, and collects one line per problem instead of stopping at
the first, so a lab hears everything at once before a long run.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .balance.campaign import clipped_samples, loadings_path, resolve_calibration, same_attitude
from .config import PspParameters
from .errors import PipelineError, RawDataError
from .io import find_balance_logs, read_balance_log, read_calibration, read_campaign
from .io.psp import find_conditions, read_condition_meta, read_frame, read_markers, read_paint_calibration


@dataclass
class CheckResult:
    problems: list[str] = field(default_factory=list)
    summary: list[str] = field(default_factory=list)


def _logs(raw_dir: Path, result: CheckResult):
    paths = find_balance_logs(raw_dir)
    logs: list = []
    seen: dict[str, Path] = {}
    for path in paths:
        try:
            log = read_balance_log(path)
        except RawDataError as exc:
            result.problems.append(str(exc))
            continue
        if log.run_id in seen:
            result.problems.append(f"{path}: run_id {log.run_id!r} already used by {seen[log.run_id].name}")
            continue
        seen[log.run_id] = path
        clipped = clipped_samples(log)
        if clipped:
            result.problems.append(f"{path}: {clipped} clipped samples (A/D at its rail); the run would be rejected")
        q_mean = float(np.mean(np.asarray(log.q_pa)))
        if log.kind == "wind_on" and not q_mean > 0:
            result.problems.append(f"{path}: wind_on run with no dynamic pressure (mean q_pa {q_mean:.3g} Pa)")
        logs.append(log)
    if not paths:
        return logs
    rates = Counter(round(log.sample_rate_hz, 6) for log in logs)
    if rates:
        usual = rates.most_common(1)[0][0]
        for log in logs:
            if round(log.sample_rate_hz, 6) != usual:
                result.problems.append(f"{log.path}: sample_rate_hz {log.sample_rate_hz:g}, the campaign's other runs {usual:g}")
    by_id = {log.run_id: log for log in logs}
    wind_on = [log for log in logs if log.kind == "wind_on"]
    paired = 0
    for log in wind_on:
        off = by_id.get(str(log.wind_off_run))
        if off is None:
            result.problems.append(f"{log.path}: its wind-off run {log.wind_off_run!r} is not in the campaign (or could not be read)")
        elif off.kind != "wind_off":
            result.problems.append(f"{log.path}: its wind-off run {log.wind_off_run!r} is a {off.kind} acquisition")
        elif not same_attitude(off, log):
            result.problems.append(
                f"{log.path}: its wind-off run {off.run_id} is at alpha {off.alpha_deg:g}, sigma {off.sigma_deg:g}, not {log.alpha_deg:g}, {log.sigma_deg:g}"
            )
        else:
            paired += 1
    zeros = sorted(log.mid_time_s for log in logs if log.kind == "no_load")
    runs_folder = raw_dir / "balance" / "runs"
    if not zeros:
        result.problems.append(f"{runs_folder}: no no_load acquisition: the electrical zero is unknown")
    elif wind_on:
        after = sum(1 for log in wind_on if log.mid_time_s > zeros[-1])
        before = sum(1 for log in wind_on if log.mid_time_s < zeros[0])
        if after:
            result.problems.append(f"{runs_folder}: no no_load acquisition after the last wind-on run: the zero of {after} runs would be extrapolated")
        if before:
            result.problems.append(f"{runs_folder}: no no_load acquisition before the first wind-on run: the zero of {before} runs would be extrapolated")
    kinds = Counter(log.kind for log in logs)
    alphas = sorted({round(log.alpha_deg, 3) for log in wind_on})
    sigmas = sorted({round(log.sigma_deg, 3) for log in wind_on})
    result.summary.append(
        f"balance: {len(paths)} logs ({kinds.get('no_load', 0)} no-load, {kinds.get('wind_off', 0)} wind-off, {kinds.get('wind_on', 0)} wind-on), "
        f"{len(paths) - len(logs)} unreadable; {paired} of {len(wind_on)} wind-on runs have their wind-off"
    )
    if wind_on:
        result.summary.append(f"  attitudes: alpha {', '.join(f'{a:g}' for a in alphas)} deg x {len(sigmas)} lace angles ({sigmas[0]:g} to {sigmas[-1]:g} deg)")
    return logs


def _psp(raw_dir: Path, campaign, result: CheckResult):
    parameters = PspParameters()
    try:
        _, markers = read_markers(raw_dir)
        if len(markers) < parameters.min_markers:
            result.problems.append(f"{raw_dir / 'psp' / 'markers.csv'}: holds {len(markers)} markers; a camera pose needs at least {parameters.min_markers}")
    except RawDataError as exc:
        result.problems.append(str(exc))
    try:
        t_k, p_pa, _, _ = read_paint_calibration(raw_dir)
        if np.unique(t_k).size < 2 or np.unique(p_pa).size < 2:
            result.problems.append(f"{raw_dir / 'psp' / 'paint_calibration.csv'}: needs at least two temperatures and two pressures to fit A(T), B(T)")
    except RawDataError as exc:
        result.problems.append(str(exc))
    folders = find_conditions(raw_dir)
    if not folders:
        result.problems.append(f"{raw_dir / 'psp' / 'conditions'}: no PSP condition folders")
    camera = campaign.psp.camera if campaign is not None and campaign.psp is not None else None
    shape = (camera.height_px, camera.width_px) if camera else None
    lines = []
    for folder in folders:
        try:
            meta = read_condition_meta(folder)
        except RawDataError as exc:
            result.problems.append(str(exc))
            continue
        for tap in meta.taps:
            if shape and not (0 <= tap.x_px < shape[1] and 0 <= tap.y_px < shape[0]):
                result.problems.append(f"{folder / 'meta.toml'}: tap {tap.name} at ({tap.x_px:g}, {tap.y_px:g}) is outside the {shape[1]}x{shape[0]} image")
        counts = {}
        for kind in ("dark", "off", "on", "flat"):
            counts[kind] = len(meta.frames[kind])
            for frame in meta.frames[kind]:
                try:
                    image = read_frame(frame)
                except RawDataError as exc:
                    result.problems.append(f"{exc}" if isinstance(frame, Path) else f"{exc} ({frame.name})")
                    continue
                if shape and image.shape != shape:
                    name = frame if isinstance(frame, Path) else f"{frame.path} page {frame.index}"
                    result.problems.append(f"{name}: size {image.shape[1]}x{image.shape[0]}, the camera is {shape[1]}x{shape[0]}")
        layout = "stacks" if meta.frames["on"] and not isinstance(meta.frames["on"][0], Path) else "frames"
        lines.append(
            f"  {meta.id}: alpha {meta.alpha_deg:g}, sigma {meta.sigma_deg:g} ({meta.surface}); {counts['dark']} dark, {counts['off']} wind-off, {counts['on']} wind-on {layout}; {len(meta.taps)} taps"
        )
    result.summary.append(f"psp: {len(folders)} conditions")
    result.summary.extend(lines)


def check_campaign(raw_dir) -> CheckResult:
    """Every problem of the campaign in ``raw_dir`` (one line each) and a summary of it."""
    raw_dir = Path(raw_dir)
    result = CheckResult()
    campaign = None
    try:
        campaign = read_campaign(raw_dir)
        result.summary.append(f"campaign {campaign.name!r}: {campaign.model.name}, {campaign.test_section} test section")
    except PipelineError as exc:
        result.problems.append(str(exc))
    if find_balance_logs(raw_dir) or (raw_dir / "balance").is_dir():
        try:
            given = read_calibration(raw_dir)
            resolved = resolve_calibration(raw_dir, given)
            line = f"calibration: {given.form} form"
            if resolved.judged is not None and resolved.loadings is not None:
                check = resolved.judged.two_sigma_check_pct
                worst = f"{np.nanmax(check):.3f} %" if np.isfinite(check).any() else "no check loads"
                line += f"; {loadings_path(raw_dir, given).name}: {len(resolved.loadings.check)} load points, check loads within {worst} of capacity (2 sigma)"
                if resolved.judged.outlier.any():
                    result.problems.append(
                        f"{loadings_path(raw_dir, given)}: {int(resolved.judged.outlier.sum())} load points are outliers (output residual above 2.5 micro-V/V): rows {', '.join(map(str, resolved.loadings.row[resolved.judged.outlier][:10]))}"
                    )
            result.summary.append(line)
        except PipelineError as exc:
            result.problems.append(str(exc))
        _logs(raw_dir, result)
    if campaign is not None and campaign.psp is not None:
        _psp(raw_dir, campaign, result)
    elif (raw_dir / "psp").is_dir() and campaign is not None:
        result.problems.append(f"{raw_dir / 'campaign.toml'}: the campaign has a psp/ folder but no [psp] section")
    verdict = "no problems" if not result.problems else f"{len(result.problems)} problem(s), listed on stderr"
    result.summary.append(f"check: {verdict}")
    return result


__all__ = ["CheckResult", "check_campaign"]
