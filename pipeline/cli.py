"""Command line: ``python -m pipeline STAGE ...`` (interfaces.md).

Thin by design: parse arguments, call one stage runner, print one line per failed input,
map the outcome to an exit status (0 success, 1 some inputs failed but products were
written, 2 the stage could not run).
"""

from __future__ import annotations

import argparse
import os
import sys
from contextlib import contextmanager
from pathlib import Path

from . import __version__
from .errors import ConfigError, PipelineError, RawDataError
from .io.atomic import remove_stale_temporaries
from .io.lock import output_lock

EXIT_OK, EXIT_INPUT_FAILED, EXIT_FATAL = 0, 1, 2

#: Files a fresh clone keeps in raw/ that do not make it a campaign.
_PLACEHOLDERS = {"README.md", ".gitkeep"}


def _cmd_demo(args) -> int:
    from tqdm import tqdm

    from .virtual_tunnel import write_demo_campaign

    raw = Path(args.raw)
    if (raw / "campaign.toml").exists():
        if args.if_missing:
            print(f"{raw}/ holds a campaign (campaign.toml); left untouched", file=sys.stderr)
            return EXIT_OK
        print(f"{raw}: already holds a campaign; the demo is written only into an empty folder", file=sys.stderr)
        return EXIT_FATAL
    if raw.exists() and any(p.name not in _PLACEHOLDERS for p in raw.iterdir()):
        print(f"{raw}: not empty but holds no campaign.toml; not writing the demo into it", file=sys.stderr)
        return EXIT_FATAL
    print(f"{raw}/ holds no campaign: writing the virtual tunnel's demo campaign there", file=sys.stderr)
    write_demo_campaign(raw, progress=lambda it, **kw: tqdm(it, disable=None, leave=False, **kw))
    return EXIT_OK


def _campaign_folder(raw) -> Path:
    raw = Path(raw)
    if not raw.is_dir():
        raise RawDataError(raw, "no such campaign folder" if not raw.exists() else "is not a folder")
    return raw


@contextmanager
def _writing(out):
    """Hold the output folder and clear what killed runs left there."""
    with output_lock(out) as folder:
        remove_stale_temporaries(folder)
        yield folder


def _status(outcomes) -> int:
    """0 all clean; 2 nothing could be produced; 1 some inputs failed, the rest produced."""
    if not any(o.failures for o in outcomes):
        return EXIT_OK
    # The QA page is written even for a campaign that yielded nothing: it does not count.
    producing = [o for o in outcomes if o.label != "qa"] or outcomes
    if not any(o.status in ("ran", "skipped (unchanged)") and o.wrote for o in producing):
        return EXIT_FATAL
    return EXIT_INPUT_FAILED


def _run_one(out, build) -> int:
    """Run the stage that ``build()`` declares (declared under the lock: the QA stage's
    inputs are the products in the folder)."""
    from .stages.all import execute

    with _writing(out):
        outcome = execute(build(), out)
    for line in outcome.failures:
        print(line, file=sys.stderr)
    if outcome.status == "failed":
        return EXIT_FATAL
    figures = ", ".join(f"{k} {v}" for k, v in outcome.figures.items())
    print(f"{outcome.label}: wrote {outcome.wrote} products" + (f" ({figures})" if figures else ""))
    return _status([outcome])


def _cmd_calibrate(args) -> int:
    from .stages.all import calibrate_spec

    raw = _campaign_folder(args.raw)
    return _run_one(args.out, lambda: calibrate_spec(raw, args.out, plots=not args.no_plots))


def _cmd_tables(args) -> int:
    from .stages.all import tables_spec

    raw = _campaign_folder(args.raw)
    return _run_one(args.out, lambda: tables_spec(raw, args.out, plots=not args.no_plots, workers=args.workers, scheduler=args.scheduler))


def _cmd_psp(args) -> int:
    from .stages.all import psp_spec

    raw = _campaign_folder(args.raw)
    return _run_one(args.out, lambda: psp_spec(raw, args.out, plots=not args.no_plots, workers=args.workers, scheduler=args.scheduler))


def _cmd_trajectory(args) -> int:
    from .stages.all import kicks_spec, trajectory_spec

    if args.kicks:
        return _run_one(args.out, lambda: kicks_spec(args.tables, args.kicks, args.out, kick_path=args.kick, workers=args.workers, scheduler=args.scheduler))
    kick = args.kick or "kicks/paper-fig10.toml"
    return _run_one(
        args.out, lambda: trajectory_spec(args.tables, kick, args.out, plots=args.plots, sweep=args.sweep, workers=args.workers, scheduler=args.scheduler)
    )


def _cmd_dispersion(args) -> int:
    from .stages.all import dispersion_spec

    return _run_one(
        args.out,
        lambda: dispersion_spec(
            args.tables, args.kick, args.out, samples=args.samples, plots=not args.no_plots, workers=args.workers, scheduler=args.scheduler
        ),
    )


def _cmd_qa(args) -> int:
    from .stages.all import qa_spec

    return _run_one(args.out, lambda: qa_spec(args.raw, args.out))


def _cmd_all(args) -> int:
    from .stages.all import run_all, summary_lines

    raw = _campaign_folder(args.raw)
    with _writing(args.out):
        outcomes = run_all(raw, args.out, kick_path=args.kick, force=args.force)
    for line in summary_lines(outcomes, args.raw, args.out):
        print(line)
    # One line per bad input, even when several stages tripped over it.
    for line in dict.fromkeys(line for outcome in outcomes for line in outcome.failures):
        print(line, file=sys.stderr)
    return _status(outcomes)


def _cmd_import(args) -> int:
    from tqdm import tqdm

    from .config import import_map_from_mapping
    from .io.campaign import read_toml
    from .io.importers import import_files

    try:
        doc = read_toml(args.map)
    except RawDataError as exc:
        raise ConfigError(exc.path, exc.reason) from None
    mapping = import_map_from_mapping(doc, args.map)
    into = Path(args.into)
    progress = lambda files: tqdm(files, disable=None, file=sys.stderr, leave=False, desc="import", unit="file")  # noqa: E731
    summary = import_files(args.sources, mapping, into, progress=progress)
    for line in summary.refused:
        print(line, file=sys.stderr)
    print(f"import: {summary.read} files read, {len(summary.written)} runs written to {into / 'balance' / 'runs'}, {len(summary.refused)} refused")
    if summary.read == 0:
        print(f"{', '.join(args.sources)}: no {mapping.source} files found", file=sys.stderr)
        return EXIT_FATAL
    if not summary.refused:
        return EXIT_OK
    return EXIT_INPUT_FAILED if summary.written else EXIT_FATAL


def _cmd_check(args) -> int:
    from .check import check_campaign

    raw = _campaign_folder(args.raw)
    result = check_campaign(raw)
    for line in result.problems:
        print(line, file=sys.stderr)
    for line in result.summary:
        print(line)
    return EXIT_INPUT_FAILED if result.problems else EXIT_OK


def _cmd_watch(args) -> int:
    from .watch import watch

    raw = _campaign_folder(args.raw)
    with _writing(args.out):
        watch(
            raw,
            args.out,
            poll_s=args.poll_interval,
            settle_s=args.settle,
            polling=args.poll,
            plots=not args.no_plots,
            emit_problem=lambda line: print(line, file=sys.stderr, flush=True),
            emit_status=lambda line: print(line, flush=True),
        )
    return EXIT_OK


def _cmd_info(args) -> int:
    from .io.provenance_info import read_provenance

    for key, value in read_provenance(args.file).items():
        print(f"{key}: {value}")
    return EXIT_OK


def _with_engine(parser):
    parser.add_argument(
        "--workers", type=int, default=None, metavar="N", help="local processes (default: every core; 1 for serial), or the workers of --scheduler local"
    )
    parser.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="a running dask.distributed scheduler (tcp://host:8786), or 'local' for a LocalCluster"
    )
    return parser


def _with_raw_and_out(parser):
    parser.add_argument("--raw", default="raw", help="campaign folder (default raw)")
    parser.add_argument("--out", default="processed", help="products folder (default processed)")
    return parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m pipeline", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"rugby-tunnel-pipeline {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="write the virtual tunnel's demo campaign")
    demo.add_argument("--raw", default="raw", help="campaign folder to create (default raw)")
    demo.add_argument("--if-missing", action="store_true", help="do nothing if the folder already holds a campaign")
    demo.set_defaults(func=_cmd_demo)

    for name, help_text, func in (
        ("calibrate", 'balance calibration: fit the rig\'s loading schedule (form "fit") or judge the given one on it', _cmd_calibrate),
        ("tables", "balance logs -> runs.nc and the alpha-sigma coefficient table", _cmd_tables),
        ("psp", "PSP conditions -> C_P maps (one NetCDF per condition)", _cmd_psp),
    ):
        stage = _with_raw_and_out(sub.add_parser(name, help=help_text))
        stage.add_argument("--no-plots", action="store_true", help="write the products only, no QA figures")
        if name != "calibrate":
            _with_engine(stage)
        stage.set_defaults(func=func)

    traj = sub.add_parser("trajectory", help="a kick file and the coefficient table -> a six-degree-of-freedom flight")
    traj.add_argument("--tables", default="processed/tables/coefficients.nc", help="coefficient table (NetCDF)")
    traj.add_argument("--kick", default=None, help="kick file (TOML; default kicks/paper-fig10.toml); with --kicks, the defaults of missing columns")
    traj.add_argument("--kicks", default=None, metavar="FILE.csv", help="many kicks, one per row -> OUT/trajectory/<stem>.nc")
    traj.add_argument("--out", default="processed", help="products folder (default processed)")
    traj.add_argument("--plots", action="store_true", help="also write the flight figures to OUT/qa")
    traj.add_argument("--sweep", action="store_true", help="also run the spin-rate x roll-angle sweep")
    _with_engine(traj)
    traj.set_defaults(func=_cmd_trajectory)
    disp = sub.add_parser("dispersion", help="Monte Carlo of a kick's spread and the tables' errors -> landing ellipse, variance split")
    disp.add_argument("--tables", default="processed/tables/coefficients.nc", help="coefficient table (NetCDF)")
    disp.add_argument("--kick", default="kicks/paper-fig10.toml", help="kick file (TOML) with [spread] and [dispersion]")
    disp.add_argument("--out", default="processed", help="products folder (default processed)")
    disp.add_argument("--samples", type=int, default=None, help="samples (default: the kick file's [dispersion] samples)")
    disp.add_argument("--no-plots", action="store_true", help="products only, no QA figures")
    _with_engine(disp)
    disp.set_defaults(func=_cmd_dispersion)
    qa = _with_raw_and_out(sub.add_parser("qa", help="the QA report processed/qa/index.html from the products"))
    qa.set_defaults(func=_cmd_qa)

    everything = _with_raw_and_out(sub.add_parser("all", help="calibrate, tables, psp, trajectory and qa; unchanged stages are skipped"))
    everything.add_argument("--kick", default="kicks/paper-fig10.toml", help="kick file for the trajectory stage")
    everything.add_argument("--force", action="store_true", help="run every stage even if unchanged")
    everything.set_defaults(func=_cmd_all)

    importer = sub.add_parser("import", help="convert a lab's TDMS, LVM or delimited-text logs into the campaign layout")
    importer.add_argument("--map", required=True, help="the import map (TOML, import.md)")
    importer.add_argument("--into", required=True, help="campaign folder: runs go to INTO/balance/runs/<run_id>.h5")
    importer.add_argument("sources", nargs="+", metavar="FILE_OR_DIR", help="source files, or folders searched for them")
    importer.set_defaults(func=_cmd_import)

    check = sub.add_parser("check", help="every problem of a campaign folder, one line each; reduces nothing")
    check.add_argument("--raw", default="raw", help="campaign folder (default raw)")
    check.set_defaults(func=_cmd_check)

    live = _with_raw_and_out(sub.add_parser("watch", help="live reduction during a tunnel entry: each run reduced as it lands (Ctrl-C to stop)"))
    live.add_argument("--poll", action="store_true", help="poll the folder instead of waiting for file-system events (network file systems)")
    live.add_argument("--poll-interval", type=float, default=0.5, help="seconds between scans (default 0.5)")
    live.add_argument("--settle", type=float, default=1.0, help="seconds a file must stay unchanged to count as complete (default 1.0)")
    live.add_argument("--no-plots", action="store_true", help="products and the page only, no QA figures")
    live.set_defaults(func=_cmd_watch)

    info = sub.add_parser("info", help="print the provenance of a product (NetCDF, JSON or PNG)")
    info.add_argument("file")
    info.set_defaults(func=_cmd_info)
    return parser


def _without_dask(args) -> None:
    """Mark dask and distributed absent for a command process that will not use them.

    xarray probes for dask whenever it builds or writes a Dataset, and a probe imports
    ``dask.array`` (or ``distributed``, to ask for a client): about a second of every
    stage's start-up (benchmarks/bench_stages.py), for in-memory Datasets that never use
    dask. A command without ``--scheduler`` never does, so before xarray is imported the
    two are marked missing (``None`` in ``sys.modules``: imports raise ImportError, which
    xarray reads as "not installed"). Only for a whole process (:func:`run`), never for a
    caller of :func:`main` that may use dask afterwards.
    """
    if getattr(args, "scheduler", None) or any(name in sys.modules for name in ("xarray", "dask", "distributed")):
        return
    for name in ("dask", "distributed"):
        sys.modules[name] = None  # type: ignore[assignment]


def main(argv=None, *, whole_process: bool = False) -> int:
    """Run one command; returns the exit status.

    ``whole_process`` (set by :func:`run`, the entry point) lets the command mark dask
    absent when it will not use it (:func:`_without_dask`).
    """
    args = build_parser().parse_args(argv)
    if whole_process:
        _without_dask(args)
    try:
        return args.func(args)
    except BrokenPipeError:  # the reader (e.g. `| head`) went away: not an error of ours
        sys.stdout = open(os.devnull, "w")
        return EXIT_OK
    except PipelineError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_FATAL
    except OSError as exc:  # the system refused something no reader anticipated: still one line
        where = exc.filename if exc.filename is not None else "pipeline"
        print(f"{where}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_FATAL
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def run() -> None:
    """The entry point of ``python -m pipeline`` and ``rugby-pipeline``: a whole process."""
    sys.exit(main(whole_process=True))


if __name__ == "__main__":  # pragma: no cover
    run()
