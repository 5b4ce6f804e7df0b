"""Every stage in order, each skipped when its inputs and parameters are unchanged."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from ..config import PspParameters, ReductionParameters
from ..errors import PipelineError
from ..io import find_balance_logs
from .report import StageReport
from .state import fresh_record, record_stage, stage_key


@dataclass
class StageOutcome:
    stage: str
    status: str  # "ran", "skipped (unchanged)", "not applicable", "failed"
    seconds: float = 0.0
    figures: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    note: str = ""


def _files(folder: Path, pattern="*"):
    return sorted(p for p in folder.rglob(pattern) if p.is_file()) if folder.is_dir() else []


def _run(out_dir, stage, inputs, parameters, runner, force) -> StageOutcome:
    start = time.perf_counter()
    key = stage_key(stage, inputs, parameters)
    entry = None if force else fresh_record(out_dir, stage, key)
    if entry is not None:
        return StageOutcome(stage, "skipped (unchanged)", 0.0, entry.get("figures", {}), entry.get("failures", []))
    try:
        report: StageReport = runner()
    except PipelineError as exc:
        return StageOutcome(stage, "failed", time.perf_counter() - start, failures=[str(exc)])
    record_stage(out_dir, stage, key, report.products, report.figures, report.failures)
    return StageOutcome(stage, "ran", time.perf_counter() - start, report.figures, report.failures)


def run_all(raw_dir, out_dir, *, kick_path, force=False) -> list[StageOutcome]:
    """tables, psp, trajectory (with figures and the spin sweep), qa."""
    from .psp import run_psp
    from .qa import run_qa
    from .tables import run_tables
    from .trajectory import run_trajectory

    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    outcomes = []
    campaign_file = raw_dir / "campaign.toml"
    logs = find_balance_logs(raw_dir)
    if logs:
        inputs = [campaign_file, raw_dir / "balance" / "calibration.toml", *logs]
        params = {"reduction": ReductionParameters().as_dict(), "plots": True}
        outcomes.append(_run(out_dir, "tables", [p for p in inputs if p.exists()], params, lambda: run_tables(raw_dir, out_dir), force))
    else:
        outcomes.append(StageOutcome("tables", "not applicable", note="no balance logs in the campaign"))
    psp_files = _files(raw_dir / "psp")
    if psp_files:
        params = {"psp": PspParameters().as_dict(), "plots": True}
        outcomes.append(_run(out_dir, "psp", [campaign_file, *psp_files], params, lambda: run_psp(raw_dir, out_dir), force))
    else:
        outcomes.append(StageOutcome("psp", "not applicable", note="no PSP data in the campaign"))
    table = out_dir / "tables" / "coefficients.nc"
    if table.exists() and outcomes[0].status != "failed":
        params = {"plots": True, "sweep": True}
        outcomes.append(
            _run(out_dir, "trajectory", [table, Path(kick_path)], params, lambda: run_trajectory(table, kick_path, out_dir, plots=True, sweep=True), force)
        )
    else:
        outcomes.append(StageOutcome("trajectory", "not applicable", note="no coefficient table"))
    products = [p for p in _files(out_dir) if "qa" not in p.relative_to(out_dir).parts[:1] and not p.name.startswith(".")]
    qa_inputs = products + _files(out_dir / "qa", "*.png") + ([campaign_file] if campaign_file.exists() else [])
    outcomes.append(_run(out_dir, "qa", qa_inputs, {"page": 1}, lambda: run_qa(raw_dir, out_dir), force))
    return outcomes


def summary_lines(outcomes, raw_dir, out_dir) -> list[str]:
    """A one-screen summary of a whole-campaign run."""
    lines = [f"campaign {raw_dir} -> {out_dir}"]
    for o in outcomes:
        f = o.figures
        if o.stage == "tables" and f:
            detail = f"{f.get('runs_reduced', '?')} wind-on runs reduced, {f.get('runs_rejected', '?')} rejected; table {f.get('table_shape')} with {f.get('table_nan_points')} NaN points"
        elif o.stage == "psp" and f:
            detail = (f"{f.get('conditions_processed', '?')} conditions; registration RMS <= {f.get('registration_rms_px_max', '?')} px; "
                      f"tap residual RMS after correction <= {f.get('tap_rms_after_pa_max', '?')} Pa")
        elif o.stage == "trajectory" and f:
            detail = f"hang time {f.get('hang_time_s')} s, max height {f.get('max_height_m')} m, lateral deviation {f.get('lateral_deviation_m')} m"
        elif o.stage == "qa" and o.status != "failed":
            detail = f"{out_dir}/qa/index.html ({f.get('figures_on_page', '?')} figures, {f.get('missing_on_page', 0)} missing)"
        else:
            detail = o.note
        timing = f" [{o.seconds:.1f} s]" if o.status == "ran" else ""
        lines.append(f"  {o.stage:<10} {o.status:<20} {detail}{timing}")
    failures = [line for o in outcomes for line in o.failures]
    if failures:
        lines.append(f"  {len(failures)} input(s) failed:")
        lines.extend(f"    {line}" for line in failures)
    return lines
