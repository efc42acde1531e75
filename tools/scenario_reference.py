"""Writes ``docs/scenario-reference.md`` from the scenario fields' one declaration in the core
(:func:`cdrl.scenarios.field_reference`). Run from the repository root after changing a field:
``python -m tools.scenario_reference``."""

from __future__ import annotations

from pathlib import Path

from cdrl import files, scenarios

PAGE = Path(__file__).resolve().parents[1] / "docs" / "scenario-reference.md"

if __name__ == "__main__":
    files.write_text(PAGE, scenarios.field_reference())
    print(f"wrote {PAGE}")
