"""The docs site's tutorials and home page run as written: every ```python block of a page, in
order, in one namespace (a page's blocks build on each other), in a fresh working folder (as
tests/test_readme.py runs the README's snippets)."""

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).parents[1] / "docs"
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(page: Path) -> list[str]:
    return BLOCK.findall(page.read_text(encoding="utf-8"))


def run_page(page: Path) -> None:
    blocks = python_blocks(page)
    assert blocks, f"{page} has no python block"
    namespace = {"__name__": "tutorial"}
    for block in blocks:
        exec(compile(block, str(page), "exec"), namespace)


PLAIN = ["index.md", "tutorials/env.md", "tutorials/train-evaluate.md"]  # need only cdrl's dependencies


@pytest.mark.parametrize("name", PLAIN)
def test_page_runs(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    run_page(DOCS / name)


def test_datasets_tutorial_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for module in ("pyarrow", "minari", "duckdb"):  # the datasets extra and the dev tools
        pytest.importorskip(module)
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MINARI_DATASETS_PATH", raising=False)  # the page sets it; restored after
    run_page(DOCS / "tutorials/datasets.md")


@pytest.mark.slow
@pytest.mark.ray
def test_ray_tutorial_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray.tune")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    run_page(DOCS / "tutorials/ray.md")


def test_every_page_with_python_code_is_run() -> None:
    run = {*PLAIN, "tutorials/datasets.md", "tutorials/ray.md"}
    with_code = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md") if python_blocks(p)}
    assert with_code == run
