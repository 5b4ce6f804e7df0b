"""Running stages: each stage's inputs and parameters declared once, one way to run them.

Every stage command (``tables``, ``psp``, ``trajectory``, ``qa``) and the whole-campaign
``all`` go through :func:`execute`: it skips a fresh stage (``all`` only), runs it, and
keeps the record of :mod:`pipeline.stages.state` (so stale products are removed whichever
command ran the stage). A refused write or a busy output folder is not a stage failure:
it propagates, and the command ends with exit status 2.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..config import CalibrationFitParameters, PspParameters, ReductionParameters
from ..errors import OutputBusyError, PipelineError, ProductWriteError
from ..io import find_balance_logs
from ..provenance import hashes_remembered
from .report import StageReport
from .state import fresh_record, read_state, record_failure, record_stage, stage_key


@dataclass(frozen=True)
class StageSpec:
    """What a stage reads, how it is parametrised, and how to run it."""

    stage: str  # the record's name: "tables", "psp", "trajectory:<kick stem>", "qa"
    inputs: tuple[Path, ...]
    parameters: dict
    run: Callable[[], StageReport]


@dataclass
class StageOutcome:
    stage: str
    status: str  # "ran", "skipped (unchanged)", "not applicable", "failed"
    seconds: float = 0.0
    figures: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    note: str = ""
    wrote: int = 0  # products written (or kept, when skipped)

    @property
    def label(self) -> str:
        return self.stage.split(":", 1)[0]


def _files(folder: Path, pattern="*"):
    return sorted(p for p in folder.rglob(pattern) if p.is_file()) if folder.is_dir() else []


def _existing(paths):
    return tuple(p for p in paths if p.is_file())


def tables_spec(raw_dir, out_dir, *, plots=True, workers=None, scheduler=None, parameters=ReductionParameters(), logs=None, cache=None) -> StageSpec:
    """The balance stage: campaign, calibration and every log (or the ``logs`` given)."""
    from .tables import run_tables

    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    logs = find_balance_logs(raw_dir) if logs is None else sorted(logs)
    inputs = _existing([raw_dir / "campaign.toml", *_files(raw_dir / "balance", "*.toml"), *_files(raw_dir / "balance", "*.csv"), *logs])
    return StageSpec(
        "tables",
        inputs,
        {"reduction": parameters.as_dict(), "plots": plots},
        lambda: run_tables(raw_dir, out_dir, parameters=parameters, plots=plots, workers=workers, scheduler=scheduler, logs=logs, cache=cache),
    )


def calibrate_spec(raw_dir, out_dir, *, plots=True, parameters=CalibrationFitParameters()) -> StageSpec:
    """The calibration stage: the calibration file and the loading schedule."""
    from .calibrate import run_calibrate

    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    inputs = _existing([*_files(raw_dir / "balance", "*.toml"), *_files(raw_dir / "balance", "*.csv")])
    return StageSpec(
        "calibrate", inputs, {"fit": parameters.as_dict(), "plots": plots}, lambda: run_calibrate(raw_dir, out_dir, parameters=parameters, plots=plots)
    )


def has_calibration_work(raw_dir) -> bool:
    """Whether the campaign's calibration is to be fitted or has a schedule to be judged on."""
    from ..balance.campaign import loadings_path
    from ..io import read_calibration

    try:
        calibration = read_calibration(raw_dir)
    except PipelineError:  # the tables stage will say what is wrong with it
        return False
    return calibration.form == "fit" or loadings_path(raw_dir, calibration).is_file()


def psp_spec(raw_dir, out_dir, *, plots=True, parameters=PspParameters(), conditions=None, cache=None, workers=None, scheduler=None) -> StageSpec:
    """The PSP stage: campaign and everything under ``psp/`` (or the ``conditions`` given)."""
    from .psp import run_psp

    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    files = _files(raw_dir / "psp")
    if conditions is not None:
        chosen = {Path(c).name for c in conditions}
        files = [
            f for f in files if "conditions" not in f.relative_to(raw_dir / "psp").parts[:1] or f.relative_to(raw_dir / "psp" / "conditions").parts[0] in chosen
        ]
    inputs = _existing([raw_dir / "campaign.toml", *files])
    return StageSpec(
        "psp",
        inputs,
        {"psp": parameters.as_dict(), "plots": plots},
        lambda: run_psp(raw_dir, out_dir, parameters=parameters, plots=plots, conditions=conditions, cache=cache, workers=workers, scheduler=scheduler),
    )


def trajectory_spec(tables, kick_path, out_dir, *, plots=True, sweep=True, workers=None, scheduler=None) -> StageSpec:
    """One kick flown from a table (its record is per kick file, so kicks coexist)."""
    from .trajectory import run_trajectory

    tables, kick_path = Path(tables), Path(kick_path)
    return StageSpec(
        f"trajectory:{kick_path.stem}",
        _existing([tables, kick_path]),
        {"plots": plots, "sweep": sweep},
        lambda: run_trajectory(tables, kick_path, out_dir, plots=plots, sweep=sweep, workers=workers, scheduler=scheduler),
    )


def kicks_spec(tables, kicks_path, out_dir, *, kick_path=None, workers=None, scheduler=None) -> StageSpec:
    """Every row of a ``--kicks`` table flown from a table (``kick_path`` gives the defaults)."""
    from ..io.kick import read_kick
    from .trajectory import run_kick_table

    tables, kicks_path = Path(tables), Path(kicks_path)
    inputs = _existing([tables, kicks_path, *([Path(kick_path)] if kick_path else [])])
    return StageSpec(
        f"kicks:{kicks_path.stem}",
        inputs,
        {},
        lambda: run_kick_table(tables, kicks_path, out_dir, defaults=read_kick(kick_path) if kick_path else None, workers=workers, scheduler=scheduler),
    )


def dispersion_spec(tables, kick_path, out_dir, *, samples=None, plots=True, workers=None, scheduler=None) -> StageSpec:
    """The Monte Carlo of a kick (its record is per kick file)."""
    from .trajectory import run_dispersion_stage

    tables, kick_path = Path(tables), Path(kick_path)
    return StageSpec(
        f"dispersion:{kick_path.stem}",
        _existing([tables, kick_path]),
        {"samples": samples, "plots": plots},
        lambda: run_dispersion_stage(tables, kick_path, out_dir, samples=samples, plots=plots, workers=workers, scheduler=scheduler),
    )


def qa_spec(raw_dir, out_dir) -> StageSpec:
    """The report page: every product, and what the other stages last recorded."""
    from .qa import run_qa

    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    products = [p for p in _files(out_dir) if p.relative_to(out_dir).parts[0] != "qa" and not p.name.startswith(".")]
    inputs = _existing([*products, *_files(out_dir / "qa", "*.png"), raw_dir / "campaign.toml"])
    stages = {name: {"status": e.get("status"), "failures": e.get("failures", [])} for name, e in read_state(out_dir).items() if name != "qa"}
    return StageSpec("qa", inputs, {"page": 2, "stages": stages}, lambda: run_qa(raw_dir, out_dir))


def execute(spec: StageSpec, out_dir, *, force=True) -> StageOutcome:
    """Run one stage (or skip it when fresh and not ``force``) and keep its record."""
    start = time.perf_counter()
    with hashes_remembered():  # the key and the products' provenance hash the same inputs
        key = stage_key(spec.stage, spec.inputs, spec.parameters)
        entry = None if force else fresh_record(out_dir, spec.stage, key)
        if entry is not None:
            return StageOutcome(
                spec.stage, "skipped (unchanged)", 0.0, entry.get("figures", {}), entry.get("failures", []), wrote=len(entry.get("products", {}))
            )
        try:
            report: StageReport = spec.run()
        except (ProductWriteError, OutputBusyError):
            raise
        except PipelineError as exc:
            record_failure(out_dir, spec.stage, [str(exc)])
            return StageOutcome(spec.stage, "failed", time.perf_counter() - start, failures=[str(exc)])
        record_stage(out_dir, spec.stage, key, report.products, report.figures, report.failures)
    return StageOutcome(spec.stage, "ran", time.perf_counter() - start, report.figures, report.failures, wrote=len(report.products))


def run_all(raw_dir, out_dir, *, kick_path, force=False) -> list[StageOutcome]:
    """calibrate, tables, psp, trajectory (with figures and the spin sweep), dispersion, qa."""
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    outcomes = []
    if has_calibration_work(raw_dir):
        outcomes.append(execute(calibrate_spec(raw_dir, out_dir), out_dir, force=force))
    else:
        outcomes.append(StageOutcome("calibrate", "not applicable", note="a given calibration and no loading schedule to judge it on"))
    if find_balance_logs(raw_dir):
        outcomes.append(execute(tables_spec(raw_dir, out_dir), out_dir, force=force))
    else:
        outcomes.append(StageOutcome("tables", "not applicable", note="no balance logs in the campaign"))
    if _files(raw_dir / "psp"):
        outcomes.append(execute(psp_spec(raw_dir, out_dir), out_dir, force=force))
    else:
        outcomes.append(StageOutcome("psp", "not applicable", note="no PSP data in the campaign"))
    table = out_dir / "tables" / "coefficients.nc"
    tables = outcomes[1]
    if tables.status in ("ran", "skipped (unchanged)") and table.exists():
        outcomes.append(execute(trajectory_spec(table, kick_path, out_dir), out_dir, force=force))
        outcomes.append(execute(dispersion_spec(table, kick_path, out_dir), out_dir, force=force))
    else:
        note = "the tables stage failed" if tables.status == "failed" else "no coefficient table"
        outcomes.append(StageOutcome("trajectory", "not applicable", note=note))
        outcomes.append(StageOutcome("dispersion", "not applicable", note=note))
    outcomes.append(execute(qa_spec(raw_dir, out_dir), out_dir, force=force))
    return outcomes


def summary_lines(outcomes, raw_dir, out_dir) -> list[str]:
    """A one-screen summary of a whole-campaign run (stdout; the failures go to stderr)."""
    lines = [f"campaign {raw_dir} -> {out_dir}"]
    for o in outcomes:
        f = o.figures
        if o.status == "failed":
            detail = "could not run (see stderr)"
        elif o.label == "calibrate" and f:
            detail = (
                f"{f.get('form')} form on {f.get('load_points')} load points ({f.get('check_points')} check); 2 sigma <= {f.get('two_sigma_fit_pct_max')} % of capacity (fit), "
                f"<= {f.get('two_sigma_check_pct_max')} % (check); {f.get('outliers')} outliers"
            )
        elif o.label == "tables" and f:
            shape = " x ".join(str(n) for n in f.get("table_shape", ()))
            detail = f"{f.get('runs_reduced', '?')} wind-on runs reduced, {f.get('runs_rejected', '?')} rejected; table {shape} (alpha x sigma) with {f.get('table_nan_points')} NaN points"
        elif o.label == "psp" and f:
            detail = (
                f"{f.get('conditions_processed', '?')} conditions, {f.get('conditions_failed', 0)} failed; registration RMS <= {f.get('registration_rms_px_max', '?')} px; "
                f"tap residual RMS after correction <= {f.get('tap_rms_after_pa_max', '?')} Pa"
            )
        elif o.label == "trajectory" and f:
            detail = f"hang time {f.get('hang_time_s')} s, max height {f.get('max_height_m')} m, lateral deviation {f.get('lateral_deviation_m')} m"
        elif o.label == "dispersion" and f:
            detail = (
                f"{f.get('samples')} samples: 95 % landing ellipse {f.get('ellipse95_semi_major_m')} x {f.get('ellipse95_semi_minor_m')} m, "
                f"tables' share of the landing variance {f.get('tables_share')}"
            )
        elif o.label == "qa":
            detail = f"{out_dir}/qa/index.html ({f.get('figures_on_page', '?')} figures, {f.get('missing_on_page', 0)} missing)"
        else:
            detail = o.note
        timing = f" [{o.seconds:.1f} s]" if o.status == "ran" else ""
        lines.append(f"  {o.label:<10} {o.status:<20} {detail}{timing}")
    failures = [line for o in outcomes for line in o.failures]
    if failures:
        lines.append(f"  {len(failures)} problem(s), one line each on stderr")
    return lines
