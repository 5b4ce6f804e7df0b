"""The command as a whole process: it marks dask absent when it will not use it."""

import subprocess
import sys

from pipeline.cli import main

_PROBE = """
import sys
from pipeline.cli import main
status = main(sys.argv[1:], whole_process={whole})
dask = sys.modules.get("dask", "not imported")
print(status, "marked" if dask is None else ("imported" if dask != "not imported" else "not imported"))
"""


def _run(args, whole):
    done = subprocess.run([sys.executable, "-c", _PROBE.format(whole=whole), *map(str, args)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()[-1].split()


def test_a_stage_process_without_a_scheduler_writes_its_products_without_dask(small_campaign, tmp_path):
    # xarray builds and writes runs.nc and coefficients.nc with dask marked missing (its
    # probes read that as "not installed"), and the products are the in-process run's.
    marked = _run(["tables", "--raw", small_campaign, "--out", tmp_path / "a", "--no-plots", "--workers", "1"], True)
    assert marked == ["0", "marked"]
    plain = _run(["tables", "--raw", small_campaign, "--out", tmp_path / "b", "--no-plots", "--workers", "1"], False)
    assert plain[0] == "0" and plain[1] != "marked"
    for name in ("balance/runs.nc", "tables/coefficients.nc"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_a_caller_of_main_keeps_its_dask(tmp_path):
    # main() inside a notebook or a test: nothing is marked, whatever the command.
    main(["info", str(tmp_path / "missing.nc")])
    assert sys.modules.get("dask", "not imported") is not None
