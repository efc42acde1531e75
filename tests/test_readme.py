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


def test_rust_snippet_is_the_crates_doctest() -> None:
    # The README's Rust example cannot run here; the crate's doc example, which `cargo test`
    # compiles and runs, must be the same code (the README's batch is 1024 radars, the
    # doctest's 64; comments and the doctest's hidden lines aside).
    root = Path(__file__).parents[1]
    readme = re.search(r"## Using the Rust crate\n\n```rust\n(.*?)```", (root / "README.md").read_text(), re.S)
    doc = re.search(r"//! ```\n(.*?)//! ```", (root / "crates/radar_core/src/lib.rs").read_text(), re.S)
    assert readme is not None and doc is not None

    def code(lines: list[str]) -> list[str]:
        stripped = (re.sub(r"\s*//.*$", "", line).strip() for line in lines)
        return [line for line in stripped if line]

    ours = code(readme.group(1).replace("1024", "64").splitlines())
    theirs = code([line.removeprefix("//!").strip() for line in doc.group(1).splitlines() if not line.startswith("//! #")])
    assert ours == [line for line in theirs if not line.startswith("assert!")]
