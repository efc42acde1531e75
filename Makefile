# The README's two commands: `make run` (set up, then the main job) and `make test` (the whole
# suite, Rust and Python, lint included). Both create the virtual environment in .venv on
# first use; uv's cache makes later set-ups quick.
VENV ?= .venv
PY := $(VENV)/bin/python
DEPS := $(VENV)/.deps-installed
export VIRTUAL_ENV := $(abspath $(VENV))

.PHONY: run test test-floor lint docs rust-test py-test build bench venv

run: build
	$(PY) -m cdrl reproduce --out results

# Everything as one job graph on two job slots (a 2-core host): the Rust suite's build needs
# no Python, so it compiles while the dependencies install; the release extension follows (cargo
# locks the target directory for a whole build); then the Python suite (the long pole, so it
# comes first) and the lint steps run side by side. Of the orders tried, this was the quickest
# on a 2-core host (docs/benchmarks.md, "The test suite, fifth pass").
test:
	$(MAKE) -j2 --output-sync=line py-test lint rust-test

# The dependencies only: `build` compiles and installs cdrl itself, once (pip's editable install
# would run a second release build through maturin's backend; ci/requirements.py says more).
# uv installs them (pip installs uv first): it resolves the same versions as pip, and on a
# 2-core host it installed them in 35 s from a warm cache where pip took 146 s, unpacking
# torch's CUDA wheels one file at a time and compiling the modules to bytecode on one core.
# The bytecode is compiled here, on both cores: where PYTHONDONTWRITEBYTECODE is set (these
# hosts set it) a module never compiled at install is compiled again by every process that
# imports it, 11 s for the test suite's stack, in every pytest worker, Ray worker and subprocess.
#
# $(call uv_install,VENV,ARGS): uv into VENV (by pip), then ARGS by uv, compiled to bytecode.
uv_install = $(1)/bin/python -m pip install --progress-bar off -q "uv>=0.5" && \
	$(1)/bin/uv pip install -q --compile-bytecode --python $(1)/bin/python $(2)

$(DEPS): pyproject.toml ci/requirements.py
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) ci/requirements.py dev > $(VENV)/requirements-dev.txt
	$(call uv_install,$(VENV),-r $(VENV)/requirements-dev.txt)
	touch $(DEPS)

venv: $(DEPS)

# Rebuilds the extension in place after any Rust change (a no-op for cargo otherwise).
build: $(DEPS)
	+PIP_QUIET=1 $(VENV)/bin/maturin develop --release -q

lint: build
	cargo fmt --all -- --check
	+cargo clippy --workspace --all-targets -- -D warnings
	$(VENV)/bin/ruff check python tests benches ci tools experiments
	$(VENV)/bin/ruff format --check python tests benches ci tools experiments
	$(PY) -m mypy
	$(PY) -m mypy.stubtest cdrl._core
	$(MAKE) docs

# The docs, warnings as errors: the site (mkdocs.yml: the prose pages, the tutorials and the
# API reference from the docstrings) into site/, the Rust crates' reference into target/doc/.
# tests/test_docs_site.py builds the site again and reads its HTML; tests/test_tutorials.py runs
# the tutorials' code. NO_MKDOCS_2_WARNING: Material's notice of its end of life (May 2027;
# Zensical, its successor, reads the same mkdocs.yml) would otherwise open every build's output.
docs: $(DEPS)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict -q
	+RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace -q

# The Python suite on the lowest versions of the main dependencies that pyproject.toml declares
# (ci/floor-constraints.txt), in its own venv; the clients whose tests skip without them
# (RLlib, torchrl) are not installed there.
FLOOR_PACKAGES := -c ci/floor-constraints.txt -e . "pytest>=8" "pytest-xdist>=3.5" "hypothesis>=6.100" "cma>=3.2" \
	"pyarrow>=15" "minari>=0.5,<0.6" "h5py>=3.10" "maturin>=1.5,<2"
test-floor:
	test -x .venv-floor/bin/python || python3 -m venv .venv-floor
	$(call uv_install,.venv-floor,$(FLOOR_PACKAGES))
	.venv-floor/bin/python -m pytest

# `+`: cargo joins make's jobserver, so that beside the other jobs it takes no more cores than
# `make -j2` has (and does not warn that the jobserver is closed to it). The binding crate has no
# Rust tests (the Python suite tests it through the extension; clippy checks it): building PyO3
# and numpy in the test profile as well would only lengthen the build.
rust-test:
	+cargo test --workspace --exclude radar_py

# `+` here too: make's output sync groups each recipe line's output and prints it when the line
# ends, but leaves a line marked for recursion alone, so pytest's progress shows as it runs
# (under `make test` the lint steps' and the Rust suite's lines still print whole).
py-test: build
	+$(PY) -m pytest

bench: build
	cargo bench -p radar_core --bench radar
	$(PY) benches/bench_vec_env.py
	$(PY) benches/bench_latency.py
	$(PY) benches/bench_train.py
