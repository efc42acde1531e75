# The documentation site: the prose pages, the tutorials (their code runs in
# tests/test_tutorials.py) and the API reference built from the docstrings. `make docs` writes it
# to site/; `make test` builds it with warnings as errors and tests/test_docs_site.py reads the
# HTML. Everything it shows is inside the site, MathJax for the formulas included (ci/docs_hooks.py
# copies it from the docs extra's package), so it reads offline; search runs where it is served.
site_name: cdrl
site_description: Constrained deep RL for cognitive-radar time allocation, with a Rust radar simulator
docs_dir: docs
site_dir: site
# Links to the pages' .html files, so that site/index.html opened as a file navigates as the
# served site does (search needs it served: `python -m http.server -d site`).
use_directory_urls: false
strict: true
# Every broken link a warning, so that strict mode fails on it (anchors included).
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - search.suggest
    - search.highlight
    - content.code.copy
  palette:
    primary: indigo
  font: false  # the system's fonts, not Google's: the site reads offline
nav:
  - Home: index.md
  - Tutorials:
      - The environment: tutorials/env.md
      - Train and evaluate: tutorials/train-evaluate.md
      - Rollout datasets (pandas, DuckDB, Minari): tutorials/datasets.md
      - Seeds and searches on Ray: tutorials/ray.md
  - The model:
      - The radar model: model.md
      - Scenario reference: scenario-reference.md
      - Decisions the paper leaves open: model-decisions.md
      - Case calibration: case-calibration.md
  - Results:
      - Findings: findings.md
      - Training: training.md
      - Benchmarks: benchmarks.md
      - Results and dataset format: results-format.md
  - Architecture: architecture.md
  - API reference:
      - Overview: api/index.md
      - Envs and scenarios: api/envs.md
      - The radar's parts and the numpy reference: api/radar.md
      - Policies, baselines and evaluation: api/evaluation.md
      - Agents: api/agents.md
      - The agents' shared parts: api/agents-parts.md
      - Rollouts and datasets: api/rollouts.md
      - Statistics, reporting and figures: api/statistics.md
      - The command line and its files: api/cli.md
      - The Rust core (cdrl._core): api/core.md
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
extra_javascript:
  - javascripts/mathjax-config.js
  - javascripts/mathjax/tex-chtml.js
hooks:
  - ci/docs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            # The docstrings are Markdown with Sphinx's habits: attributes documented by `#:`
            # comments (griffe-sphinx reads them) and cross-references as roles
            # (ci/docs_roles.py turns them into links).
            docstring_style: null
            # Source and stubs only: cdrl._core is documented by its stub, whatever extension
            # is built (inspecting it would prefer the Rust doc comments).
            allow_inspection: false
            extensions: [griffe_sphinx, ci/docs_roles.py:SphinxRoles]
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
