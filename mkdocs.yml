# The API reference, built from the docstrings (`make docs`; `make test` builds it with
# warnings as errors). The project's prose docs are the Markdown files beside docs/api/.
site_name: cdrl API reference
docs_dir: docs/api
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Overview: index.md
  - Envs and scenarios: envs.md
  - Policies, baselines and evaluation: evaluation.md
  - Agents: agents.md
  - Rollouts and datasets: rollouts.md
  - Statistics and reporting: statistics.md
  - The Rust core (cdrl._core): core.md
plugins:
  - mkdocstrings:
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            members_order: source
            filters: ["!^_"]
