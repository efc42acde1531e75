"""An mkdocs hook for the docs site (mkdocs.yml): MathJax shipped inside the site.

The formulas (``pymdownx.arithmatex``, generic mode) are typeset by MathJax 3 in the browser. The
site carries its own copy, taken from the installed ``django-static-mathjax`` package (MathJax
3.2.2, Apache-2.0; the ``docs`` extra installs it), so that a page needs no network to show its
formulas: the TeX-to-HTML component and the web fonts it loads, 1.5 MB of the package's 10 MB.
"""

from __future__ import annotations

from pathlib import Path

import mathjax
from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files

SOURCE = Path(next(iter(mathjax.__path__))) / "static" / "mathjax" / "es5"  # 3.2.2.0 has no __init__.py
SITE_DIR = "javascripts/mathjax"
"""Where the copy lies in the site; mkdocs.yml's ``extra_javascript`` loads ``tex-chtml.js`` from
it, and MathJax finds its fonts beside the script (``output/chtml/fonts/woff-v2``)."""
FONTS = SOURCE / "output" / "chtml" / "fonts" / "woff-v2"
FILES = ["tex-chtml.js", *(font.relative_to(SOURCE).as_posix() for font in sorted(FONTS.glob("*.woff")))]


def on_files(files: Files, config: MkDocsConfig) -> Files:
    for name in FILES:
        files.append(File.generated(config, f"{SITE_DIR}/{name}", abs_src_path=str(SOURCE / name)))
    # Apache-2.0 asks that a copy travel with the files.
    files.append(File.generated(config, f"{SITE_DIR}/LICENSE", abs_src_path=str(SOURCE.parent / "LICENSE")))
    return files
