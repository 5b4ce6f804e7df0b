"""Live reduction during a tunnel entry: ``python -m pipeline watch --raw DIR --out DIR``.

The loop scans the campaign folder, woken by watchdog's file-system events (inotify on
Linux; ``--poll`` uses watchdog's polling observer, for network file systems) and in any
case every ``poll_s``. A file is *complete* when its size and modification time have not
changed for ``settle_s`` and it reads (an HDF5 log opens and passes the header check; a
PSP condition has its ``meta.toml`` and its frames, all settled). A log still being written
is therefore never read half-way, and one that stays unreadable once settled is a bad file:
its one stderr line is printed when it arrives, once.

Each new complete log costs its own reduction only: per-run outcomes are kept in
``OUT/.run-cache`` (:class:`~pipeline.io.run_cache.RunCache`) under keys that include the
zero interpolated at the run's time, so a run is re-reduced only when a new no-load
acquisition changes its zero, and a restart reduces nothing twice. The products are then
rewritten by the same stage code as a batch ``tables`` / ``psp`` over the same files, so
they are the batch products.

What waits, and why: a wind-on run whose wind-off has not arrived (it would be rejected by
a batch run; here it waits), and everything before the first no-load acquisition (the
electrical zero is unknown). A run after the last no-load so far is reduced at once with
the zero held from it (flagged ``zero_extrapolated``) and redone when the closing no-load
arrives, so a bad run is seen while the model is still on the sting.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path

from .errors import PipelineError, RawDataError
from .io.balance_log import read_balance_log_header
from .io.run_cache import RunCache


@dataclass
class _Seen:
    signature: tuple
    changed_at: float


@dataclass
class WatchState:
    """What the loop knows between scans."""

    seen: dict = field(default_factory=dict)  # path -> _Seen
    headers: dict = field(default_factory=dict)  # (path, signature) -> header or RawDataError
    reduced_logs: tuple | None = None
    calibration: tuple | None = None
    provisional: int = 0
    reduced_conditions: tuple | None = None
    printed: set = field(default_factory=set)
    arrived: list = field(default_factory=list)  # (time, name), newest first
    waiting: list = field(default_factory=list)
    rejected: list = field(default_factory=list)
    updates: int = 0


def _signature(path: Path):
    try:
        stat = path.stat()
    except OSError:
        return None
    return (stat.st_size, stat.st_mtime_ns)


def _settled(state: WatchState, paths, now: float, settle_s: float) -> list[Path]:
    settled = []
    for path in paths:
        signature = _signature(path)
        if signature is None:
            continue
        seen = state.seen.get(path)
        if seen is None or seen.signature != signature:
            state.seen[path] = _Seen(signature, now)
            continue
        if now - seen.changed_at >= settle_s:
            settled.append(path)
    return settled


def _header(state: WatchState, path: Path):
    key = (path, state.seen[path].signature)
    if key not in state.headers:
        try:
            state.headers[key] = read_balance_log_header(path)
        except RawDataError as exc:
            state.headers[key] = exc
    return state.headers[key]


def _utc() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%d %H:%M:%S")


def complete_logs(state: WatchState, raw_dir: Path, now: float, settle_s: float):
    """The settled logs to reduce, and what waits (``(what, why)`` rows)."""
    from .io import find_balance_logs

    settled = _settled(state, find_balance_logs(raw_dir), now, settle_s)
    headers = {path: _header(state, path) for path in settled}
    good = {path: h for path, h in headers.items() if not isinstance(h, Exception)}
    ids = {h.run_id: h for h in good.values()}
    waiting = []
    if not any(h.kind == "no_load" for h in good.values()):
        if good:
            waiting.append(("every run", "no no-load acquisition yet: the electrical zero is unknown"))
        return [], waiting
    chosen = []
    for path in settled:
        h = headers[path]
        if not isinstance(h, Exception) and h.kind == "wind_on" and h.wind_off_run not in ids:
            waiting.append((f"wind-on run {h.run_id} ({path.name})", f"its wind-off run {h.wind_off_run} has not been acquired yet"))
            continue
        chosen.append(path)
    if not any(not isinstance(headers[p], Exception) and headers[p].kind == "wind_on" for p in chosen):
        waiting.append(("the table", "no wind-on run with its wind-off yet"))
        return [], waiting
    return chosen, waiting


def complete_conditions(state: WatchState, raw_dir: Path, now: float, settle_s: float) -> list[Path]:
    """PSP condition folders whose ``meta.toml`` and frames have all settled."""
    from .io.psp import find_conditions

    ready = []
    for folder in find_conditions(raw_dir):
        files = sorted(p for p in folder.rglob("*") if p.is_file())
        names = {p.name for p in files}
        has_frames = any(n.startswith("off") for n in names) and any(n.startswith("on") for n in names)
        if "meta.toml" in names and has_frames and len(_settled(state, files, now, settle_s)) == len(files):
            ready.append(folder)
    return ready


def _print_new(state: WatchState, lines, emit) -> None:
    for line in lines:
        if line not in state.printed:
            state.printed.add(line)
            state.rejected.append(line)
            emit(line)


def update(
    raw_dir: Path,
    out_dir: Path,
    state: WatchState,
    cache: RunCache,
    *,
    now: float,
    settle_s: float,
    plots: bool,
    emit_problem: Callable,
    emit_status: Callable,
    started: str,
) -> bool:
    """One scan: reduce what became complete, rewrite the products and the page.

    Returns whether anything was reduced.
    """
    from .stages.all import calibrate_spec, execute, has_calibration_work, psp_spec, qa_spec, tables_spec
    from .stages.qa import LiveStatus, run_qa

    calibration_files = sorted(p for p in (raw_dir / "balance").glob("*") if p.suffix in (".toml", ".csv")) if (raw_dir / "balance").is_dir() else []
    calibration_key = tuple((p, _signature(p)) for p in calibration_files)
    if calibration_key != state.calibration and has_calibration_work(raw_dir):
        outcome = execute(calibrate_spec(raw_dir, out_dir, plots=plots), out_dir)
        _print_new(state, outcome.failures, emit_problem)
        emit_status(f"{_utc()} calibrate: {outcome.status}")
    state.calibration = calibration_key
    logs, waiting = complete_logs(state, raw_dir, now, settle_s)
    conditions = complete_conditions(state, raw_dir, now, settle_s) if (raw_dir / "psp").is_dir() else []
    log_key = tuple((p, state.seen[p].signature) for p in logs)
    condition_key = tuple((c, tuple(state.seen[p].signature for p in sorted(c.rglob("*")) if p in state.seen)) for c in conditions)
    changed = False
    if logs and log_key != state.reduced_logs:
        new = [p for p, _ in log_key if state.reduced_logs is None or (p, state.seen[p].signature) not in state.reduced_logs]
        # One process: the observer is a thread, and a process with threads must not fork.
        outcome = execute(tables_spec(raw_dir, out_dir, plots=plots, logs=logs, cache=cache, workers=1), out_dir)
        _print_new(state, outcome.failures, emit_problem)
        state.reduced_logs = log_key
        state.arrived[:0] = [(_utc(), p.name) for p in reversed(new)]
        changed = True
        f = outcome.figures
        state.provisional = f.get("runs_zero_extrapolated", 0)
        emit_status(
            f"{_utc()} tables: {f.get('runs_reduced', 0)} wind-on runs reduced, {f.get('runs_rejected', 0)} rejected, "
            f"{len(waiting)} waiting; {len(new)} new file(s), {cache.misses} reductions so far"
        )
    if conditions and condition_key != state.reduced_conditions:
        new = [c for c, _ in condition_key if state.reduced_conditions is None or c not in dict(state.reduced_conditions)]
        outcome = execute(psp_spec(raw_dir, out_dir, plots=plots, conditions=conditions, cache=cache, workers=1), out_dir)  # no fork: see tables
        _print_new(state, outcome.failures, emit_problem)
        state.reduced_conditions = condition_key
        state.arrived[:0] = [(_utc(), f"psp/conditions/{c.name}") for c in reversed(new)]
        changed = True
        emit_status(f"{_utc()} psp: {outcome.figures.get('conditions_processed', 0)} conditions reduced")
    if state.provisional:
        waiting.append(
            (
                f"{state.provisional} reduced runs",
                "provisional: their zero is held from the last no-load acquisition; they are redone when the next one arrives",
            )
        )
    if changed or waiting != state.waiting:
        state.waiting = waiting
        live = LiveStatus(started, tuple(state.arrived), tuple(state.waiting), tuple(state.rejected))
        execute(replace(qa_spec(raw_dir, out_dir), run=lambda: run_qa(raw_dir, out_dir, live=live)), out_dir)
        state.updates += 1
    return changed


def watch(
    raw_dir,
    out_dir,
    *,
    poll_s: float = 0.5,
    settle_s: float = 1.0,
    polling: bool = False,
    plots: bool = True,
    stop: threading.Event | None = None,
    emit_problem: Callable = print,
    emit_status: Callable = print,
) -> WatchState:
    """Reduce what is in ``raw_dir``, then every file that completes, until ``stop`` is set.

    Returns the final :class:`WatchState`. SIGINT and SIGTERM (in the main thread) set
    ``stop``; the scan in hand finishes, its products written, before the loop ends. Run it
    in a process of its own (as the command does): netCDF and HDF5 are not safe to call
    from two threads at once, so nothing else in the process may read products meanwhile.
    """
    from watchdog.events import FileSystemEventHandler
    from watchdog.observers import Observer
    from watchdog.observers.polling import PollingObserver

    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    if not raw_dir.is_dir():
        raise RawDataError(raw_dir, "no such campaign folder")
    stop = stop or threading.Event()
    wake = threading.Event()

    class _Wake(FileSystemEventHandler):
        def on_any_event(self, event):
            wake.set()

    observer = PollingObserver(timeout=max(poll_s, 0.5)) if polling else Observer()
    observer.schedule(_Wake(), str(raw_dir), recursive=True)
    observer.start()
    if threading.current_thread() is threading.main_thread():

        def _stop(*_):
            stop.set()
            wake.set()

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _stop)
    state = WatchState()
    cache = RunCache(out_dir)
    started = _utc()
    emit_status(f"{started} watching {raw_dir} -> {out_dir} (Ctrl-C to stop)")
    try:
        while not stop.is_set():
            try:
                update(
                    raw_dir,
                    out_dir,
                    state,
                    cache,
                    now=time.monotonic(),
                    settle_s=settle_s,
                    plots=plots,
                    emit_problem=emit_problem,
                    emit_status=emit_status,
                    started=started,
                )
            except PipelineError as exc:  # the campaign cannot be reduced yet (say, no calibration): say so once
                _print_new(state, [str(exc)], emit_problem)
            wake.wait(timeout=poll_s)
            wake.clear()
            time.sleep(min(0.05, poll_s))  # let a burst of events settle into one scan
    finally:
        observer.stop()
        observer.join(timeout=5)
    emit_status(f"{_utc()} watch stopped: {cache.misses} runs reduced in this session, {cache.hits} read back")
    return state
