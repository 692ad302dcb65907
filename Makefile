# The README's two commands: `make demo` and `make test`. Each creates the
# virtual environment on first use and installs the package with its extras.

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
OUT    ?= out

.PHONY: install browser demo test test-dispatch lint docs docs-shots bench urdf clean

# The compiled core is built by the editable install (scikit-build-core and
# CMake, about a minute on 2 cores). Its build requirements (pyproject.toml's
# [build-system]) go into the environment first and the build runs without
# isolation, so that it compiles against the very pin wheel that runs it.
BUILD_REQS := "scikit-build-core>=0.10" "nanobind>=2.4" "cmeel-eigen>=3.4" "pin==4.1.0"

$(STAMP): pyproject.toml CMakeLists.txt $(wildcard csrc/*.cpp csrc/*.hpp)
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet $(BUILD_REQS)
	$(PY) -m pip install --quiet --no-build-isolation -e ".[dev,viz,study,bench,docs,lin,ocp,ident,gym]"
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/planar-pm paper --out $(OUT)
	$(VENV)/bin/planar-pm demo --robot all --out $(OUT)
	$(VENV)/bin/planar-pm workspace --robot 3-RRR --phi 0 --phi-range -0.35 0.35 --out $(OUT)/maps/3-rrr
	$(VENV)/bin/planar-pm workspace --robot 3-RPR --out $(OUT)/maps/3-rpr
	$(VENV)/bin/planar-pm workspace --robot five-bar --out $(OUT)/maps/five-bar

# The browser test needs Chromium (Debian package): installed here when missing
# and running as root (CI, the project's machines); elsewhere the test skips.
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium (apt-get) for the browser test"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "chromium not found and not root: the browser test will skip"; \
	  fi; }

test: $(STAMP) browser
	$(PY) -m pytest

# The tests that read or write generated numbers (checked-in files, pinned
# records; marked generated_numbers) once more with numpy's CPU-specific
# kernels disabled, as on another CPU (tests/run_other_dispatch.py says which,
# and skips on a CPU that has none). .ci/run runs it after make test.
test-dispatch: $(STAMP)
	$(PY) tests/run_other_dispatch.py -q

lint: $(STAMP)
	$(VENV)/bin/ruff check planar_pm tests benchmarks studies examples docs
	$(VENV)/bin/ruff format --check planar_pm tests benchmarks studies examples docs
	$(VENV)/bin/mypy
	$(VENV)/bin/lint-imports --no-cache

# The documentation site, strict: every warning (a broken reference, a name
# not found, an undocumented parameter) fails the build. Open
# docs/_build/html/index.html.
docs: $(STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -n -q -b html -d docs/_build/doctrees docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"

# Screenshots of a few built pages in headless Chromium (docs/_build/shots/).
docs-shots: docs browser
	$(PY) docs/screenshots.py

bench: $(STAMP)
	$(PY) benchmarks/bench_kinematics.py
	$(PY) benchmarks/bench_dynamics.py
	$(PY) benchmarks/bench_simulation.py
	$(PY) benchmarks/bench_closed_loop.py
	$(PY) benchmarks/bench_kinds.py
	$(PY) benchmarks/bench_derivatives.py
	$(PY) benchmarks/bench_analysis.py
	$(PY) benchmarks/bench_mujoco.py
	$(PY) benchmarks/bench_envs.py
	$(PY) benchmarks/bench_study.py

# Regenerates the checked-in robot files on purpose (planar-pm urdf alone
# writes to standard output, never into the package's data).
urdf: $(STAMP)
	$(VENV)/bin/planar-pm urdf --robot all --out urdf

clean:
	rm -rf $(VENV) $(OUT) build docs/_build docs/api planar_pm/_compiled*.so .pytest_cache .mypy_cache .ruff_cache .import_linter_cache
