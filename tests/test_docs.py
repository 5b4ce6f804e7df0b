"""The documentation builds without a warning, and its examples run (so neither rots)."""

from __future__ import annotations

import os
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script, monkeypatch, tmp_path):
    import matplotlib

    matplotlib.use("Agg")  # a test's choice of backend, not the package's
    import matplotlib.pyplot as plt

    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    try:
        runpy.run_path(str(script), run_name="__main__")
        assert plt.get_fignums(), f"{script.name} drew no figure"
    finally:
        plt.close("all")


def test_docs_build_without_warnings(tmp_path):
    # `make docs`: Sphinx with warnings as errors; the examples run inside the build and
    # their figures land in the pages.
    out = tmp_path / "html"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(ROOT / "docs"), str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    for page in ("index", "guide", "api", "examples"):
        assert (out / f"{page}.html").is_file(), page
    api = (out / "api.html").read_text()
    for name in ("open_table", "fly_many", "reduce_balance", "reduce_psp", "disperse"):
        assert f"pipeline.{name}" in api or f'id="pipeline.{name}"' in api, name
    images = sorted(p.name for p in (out / "_images").glob("*.png"))
    assert {f"{p.stem}.png" for p in EXAMPLES} <= set(images), images
