"""The PSP stage: ``raw/psp`` -> ``processed/psp/<condition>.nc`` (+ QA figures)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tqdm import tqdm

from ..config import PspParameters
from ..errors import RawDataError
from ..io.figures import save_figure
from ..io.netcdf import write_dataset_atomic
from ..io.psp import find_conditions
from ..io.run_cache import cache_key, file_identity
from ..parallel import parallel_map
from ..provenance import provenance_attrs
from ..psp.campaign import prepare_psp_campaign, reduce_condition_job
from .report import StageReport


def _condition_key(folder: Path, shared_inputs, parameters: PspParameters) -> str:
    files = sorted(p for p in [*shared_inputs, *folder.rglob("*")] if p.is_file())
    return cache_key("psp", parameters.as_dict(), [(str(p.parent), file_identity(p)) for p in files])


def run_psp(
    raw_dir, out_dir, *, parameters: PspParameters = PspParameters(), plots: bool = True, conditions=None, cache=None, workers=None, scheduler=None
) -> StageReport:
    """Reduce every PSP condition of a campaign (or the ``conditions`` folders given); a bad
    condition is reported and skipped. With a ``cache`` (:class:`~pipeline.io.run_cache.RunCache`)
    a condition whose files are unchanged is not reduced again."""
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    report = StageReport("psp")
    setup = prepare_psp_campaign(raw_dir, parameters)
    calibration = setup.calibration
    report.figures["paint_calibration_residual_rms"] = round(calibration.residual_rms, 6)
    folders = find_conditions(raw_dir) if conditions is None else sorted(Path(c) for c in conditions)
    if not folders:
        raise RawDataError(raw_dir / "psp" / "conditions", "no PSP condition folders")
    shared_inputs = list(setup.shared_inputs)
    datasets = {}
    jobs, keys = [], {}
    for folder in folders:
        key = _condition_key(folder, shared_inputs, parameters) if cache is not None else None
        cached = cache.get(key) if cache is not None else None
        if cached is not None:
            datasets[folder] = cached
            continue
        keys[folder] = key
        jobs.append(setup.job(folder))
    progress = lambda it, total=None: tqdm(it, total=total, disable=None, file=sys.stderr, leave=False, desc="PSP conditions", unit="condition")  # noqa: E731
    # One condition per job, on every core unless asked (2 workers: 2.2-2.5 s instead of
    # 2.7 s on the demo's 7 conditions, benchmarks/bench_stages.py).
    for outcome in parallel_map(reduce_condition_job, jobs, workers=workers, scheduler=scheduler, min_jobs=2, chunksize=1, progress=progress):
        if outcome.failure is not None:
            report.fail(outcome.failure)
            continue
        datasets[outcome.folder] = outcome.dataset
        if cache is not None:
            cache.put(keys[outcome.folder], outcome.dataset)
    datasets = {ds.attrs["condition"]: ds for _, ds in sorted(datasets.items())}
    for name, ds in datasets.items():
        report.products.append(write_dataset_atomic(ds, out_dir / "psp" / f"{name}.nc"))
    report.figures["conditions_processed"] = len(datasets)
    report.figures["conditions_failed"] = len(folders) - len(datasets)
    if datasets:
        report.figures["registration_rms_px_max"] = round(max(d.attrs["registration_rms_px"] for d in datasets.values()), 3)
        report.figures["tap_rms_after_pa_max"] = round(max(d.attrs["tap_residual_rms_after_pa"] for d in datasets.values()), 1)
    if plots and datasets:
        from ..qa import psp as figs

        qa = out_dir / "qa"
        condition_hashes = {}
        for ds in datasets.values():
            condition_hashes.update(json.loads(ds.attrs["input_sha256"]))
        prov = provenance_attrs("psp", condition_hashes, parameters.as_dict())
        for name, fig in figs.psp_figures(datasets, calibration, setup.chamber).items():
            report.products.append(save_figure(fig, qa / f"{name}.png", provenance=prov))
    return report
