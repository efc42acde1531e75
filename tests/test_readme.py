"""The README's Python quick start runs as written."""

import re
from pathlib import Path


def test_quick_start_snippet_runs() -> None:
    text = (Path(__file__).parents[1] / "README.md").read_text()
    snippet = re.search(r"## Quick start \(Python\)\n\n```python\n(.*?)```", text, re.S)
    assert snippet is not None
    exec(compile(snippet.group(1), "README.md", "exec"), {"__name__": "readme"})


def test_rollouts_snippet_runs() -> None:
    text = (Path(__file__).parents[1] / "README.md").read_text()
    snippet = re.search(r"## Rollouts and datasets\n\n```python\n(.*?)```", text, re.S)
    assert snippet is not None
    exec(compile(snippet.group(1), "README.md", "exec"), {"__name__": "readme"})
