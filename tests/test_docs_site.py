"""The docs site as a reader gets it: built strictly (mkdocs.yml) once into a temporary folder,
then read as HTML. Every page of docs/ is in the navigation, no cross-reference role is left as
literal text, search has its index, the formulas' MathJax is inside the site, and the Rust
core's classes show their methods."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

for module in ("mkdocs", "material", "mkdocstrings_handlers.python", "griffe_sphinx", "mathjax"):
    pytest.importorskip(module)  # the docs extra; `make test` installs it (not the floor's venv)

ROOT = Path(__file__).parents[1]
DOCS = ROOT / "docs"
ROLES = (":class:`", ":mod:`", ":func:`", ":meth:`", ":attr:`", ":data:`", ":exc:`")
# A role that survived as text renders as ":class:<code>x</code>" (the backticks became code).
RENDERED_ROLE = re.compile(r":(?:class|mod|func|meth|attr|data|exc|obj):(?:<code>|`)")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    mkdocs = [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(out)]
    done = subprocess.run(mkdocs, cwd=ROOT, capture_output=True, text=True, env=os.environ | {"NO_MKDOCS_2_WARNING": "1"})
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def pages() -> list[str]:
    """Every Markdown page of docs/, as mkdocs names it (``api/core.md``)."""
    return sorted(p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md"))


def html_of(page: str) -> str:
    return page.removesuffix(".md") + ".html"


def test_every_page_is_in_the_navigation(site: Path) -> None:
    home = (site / "index.html").read_text(encoding="utf-8")
    nav = home[home.index('<nav class="md-nav md-nav--primary"') :]
    linked = set(re.findall(r'class="md-nav__link[^"]*"[^>]*href="([^"#]+)"|href="([^"#]+)"[^>]*class="md-nav__link', nav))
    hrefs = {a or b for a, b in linked}
    missing = [page for page in pages() if html_of(page) not in hrefs]
    assert not missing, f"pages not in the navigation: {missing}"
    for page in pages():
        assert (site / html_of(page)).is_file(), page


def test_no_role_is_left_as_text(site: Path) -> None:
    found = {}
    for html in site.rglob("*.html"):
        text = html.read_text(encoding="utf-8")
        hits = RENDERED_ROLE.findall(text) + [role for role in ROLES if role in text]
        if hits:
            found[html.relative_to(site).as_posix()] = hits[:3]
    assert not found, found


def test_roles_render_as_links(site: Path) -> None:
    # The package docstring's :mod:`cdrl.envs` and :class:`~cdrl.agents.training.Algorithm`
    # in the agents' docstrings become links to their pages.
    overview = (site / "api/index.html").read_text(encoding="utf-8")
    assert re.search(r'<a class="autorefs autorefs-internal"[^>]*href="envs\.html#cdrl\.envs"', overview)
    agents = (site / "api/agents.html").read_text(encoding="utf-8")
    assert 'href="#cdrl.agents.training.Algorithm"' in agents


# The entry point: the API reference is for what cdrl ships to its users (the maintainers' offline
# tools live outside the package, in tools/).
UNDOCUMENTED = {"cdrl.__main__"}


def test_every_module_is_in_the_api_reference() -> None:
    package = ROOT / "python"
    modules = {
        ".".join(p.relative_to(package).with_suffix("").parts).removesuffix(".__init__")
        for p in [*package.rglob("*.py"), *package.rglob("*.pyi")]
    }
    documented = {
        line.split()[1]
        for page in (DOCS / "api").glob("*.md")
        for line in page.read_text().splitlines()
        if line.startswith("::: ")
    }
    assert not modules - documented - UNDOCUMENTED, "modules missing from docs/api/*.md"


def test_search_has_every_page(site: Path) -> None:
    index = json.loads((site / "search/search_index.json").read_text(encoding="utf-8"))
    locations = {doc["location"].split("#")[0] for doc in index["docs"]}
    assert {html_of(page) for page in pages()} - {"index.html"} <= locations


def test_math_is_typeset_by_a_local_mathjax(site: Path) -> None:
    model = (site / "model.html").read_text(encoding="utf-8")
    assert model.count('class="arithmatex"') >= 10
    scripts = re.findall(r'<script[^>]*src="([^"]+)"', model)
    assert "javascripts/mathjax/tex-chtml.js" in {s.removeprefix("./") for s in scripts}
    assert not [s for s in scripts if re.match(r"(https?:)?//", s)], scripts
    assert (site / "javascripts/mathjax/tex-chtml.js").stat().st_size > 500_000
    fonts = list((site / "javascripts/mathjax/output/chtml/fonts/woff-v2").glob("*.woff"))
    assert len(fonts) >= 20
    assert (site / "javascripts/mathjax/LICENSE").is_file()  # Apache-2.0 travels with it


def test_the_core_page_shows_the_methods(site: Path) -> None:
    core = (site / "api/core.html").read_text(encoding="utf-8")
    for method in ("reset", "step", "step_levels", "collect", "baseline_actions", "tracks", "get_state"):
        assert f'id="cdrl._core.VecEnv.{method}"' in core, method
    assert "(T, M, N)" in core  # collect's shapes, from the stub's docstring
    assert 'id="cdrl._core._StepOutputs.observations"' in core
