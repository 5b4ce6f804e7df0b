"""docs/reliability.md is generated from this suite (`make reliability`): it must list
every case, so a case added without regenerating the page fails here."""

from __future__ import annotations

from pathlib import Path

from test_bad_inputs import CASES

DOC = Path(__file__).resolve().parents[2] / "docs" / "reliability.md"


def test_the_page_lists_every_case():
    text = DOC.read_text()
    missing = [c.id for c in CASES if f"| `{c.id}` |" not in text]
    assert not missing, f"regenerate docs/reliability.md with `make reliability`: {missing}"
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    assert len(rows) >= len(CASES) + 20  # the system-fault cases too
