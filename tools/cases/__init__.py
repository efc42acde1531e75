"""The offline tools that generate and calibrate the frozen test episodes; not part of the
installed library.

``cdrl`` ships the case files these tools write (``python/cdrl/scenarios/*.toml``) and their
loader; the tools stay here, run from the repository root:

- ``narrative``: every sentence the paper writes about its test episodes, quoted beside its check;
- ``paper_cells``: the paper's Table of baseline utilities, ours under a calibration's parameters,
  and the loss and orderings between them;
- ``calibrate_cases``: the search that chooses the frozen episodes, SNR0 and Case III's arc
  (``python -m tools.cases.calibrate_cases --case4 shared``);
- ``calibration_report``: ``docs/case-calibration.md`` and its figure from the committed record
  (``python -m tools.cases.calibration_report``);
- ``make_cases``: the case files from that record (``python -m tools.cases.make_cases``);
- ``make_dense``: the dense scenarios beyond five track slots (``python -m tools.cases.make_dense``).
"""

from __future__ import annotations

from pathlib import Path

#: The repository's root.
ROOT = Path(__file__).resolve().parents[2]
#: The runtime package's scenario folder, where the tools write the case files and the
#: calibration record (``cdrl.scenarios`` loads and ships the files).
SCENARIOS = ROOT / "python" / "cdrl" / "scenarios"
#: The docs site's pages, where the calibration's report goes.
DOCS = ROOT / "docs"
