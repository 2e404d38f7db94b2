# Developer entry points.  Needs only a python3 (3.11) on PATH: everything
# else is installed into a venv inside the checkout (.venv), pinned by
# requirements.txt.  The venv is reused until one of its inputs changes.

PYTHON      ?= python3
VENV        ?= .venv
VENV_OLDEST ?= .venv-oldest
PYTEST_ARGS ?=
# pip inside the venvs, pinned: the python3's own pip (23.2 here) turns
# `pip install -e .` of a setup.py-only project into a legacy `setup.py
# develop`, which honours setup.cfg's script_dir and puts `stewart` in
# $(VENV)/lib/stewart_platform/ instead of $(VENV)/bin/.  Newer pip does a
# PEP 660 editable install (console scripts in $(VENV)/bin/).
PIP_VERSION ?= 26.3

STAMP        := $(VENV)/.stamp
STAMP_OLDEST := $(VENV_OLDEST)/.stamp
PKG_INPUTS   := setup.py setup.cfg package.xml

# Keep DDS discovery on this machine for anything started from here.
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export MPLBACKEND ?= Agg
export PIP_DISABLE_PIP_VERSION_CHECK := 1

PIP_QUIET := -q

.PHONY: all venv venv-oldest demo test lint bench test-oldest colcon clean distclean

all: test

venv: $(STAMP)
venv-oldest: $(STAMP_OLDEST)

# $(1) = venv dir, $(2) = requirements file
define make_venv
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' || \
	  { echo "error: $(PYTHON) is not Python 3.11 (the lock files are for 3.11); set PYTHON=..." >&2; exit 1; }
	@echo "==> creating/updating $(1) from $(2)"
	@test -x $(1)/bin/python || $(PYTHON) -m venv $(1)
	@touch $(1)/COLCON_IGNORE
	$(1)/bin/python -m pip install $(PIP_QUIET) pip==$(PIP_VERSION)
	$(1)/bin/python -m pip install $(PIP_QUIET) -r $(2)
	PYTHONWARNINGS=ignore::UserWarning \
	  $(1)/bin/python -m pip install $(PIP_QUIET) --no-deps --no-build-isolation -e .
	@touch $(1)/.stamp
endef

$(STAMP): requirements.txt $(PKG_INPUTS)
	$(call make_venv,$(VENV),requirements.txt)

$(STAMP_OLDEST): requirements-oldest.txt $(PKG_INPUTS)
	$(call make_venv,$(VENV_OLDEST),requirements-oldest.txt)

demo: $(STAMP)
	$(VENV)/bin/stewart demo --out out/demo
	@echo "==> demo report written under $(CURDIR)/out/demo/"

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q test $(PYTEST_ARGS)

# The lint alone (make test runs it too, in test/test_lint.py).
lint: $(STAMP)
	$(VENV)/bin/ruff check .

bench: $(STAMP)
	$(VENV)/bin/python bench/run.py

# ROS-free model tests (marker `model`) against the oldest supported deps.
test-oldest: $(STAMP_OLDEST)
	$(VENV_OLDEST)/bin/python -m pytest -q -m model test $(PYTEST_ARGS)

colcon: $(STAMP)
	$(VENV)/bin/colcon --log-base log build --base-paths . --build-base build --install-base install
	@echo "==> installed into $(CURDIR)/install (source install/setup.bash, with AMENT_PREFIX_PATH=$(CURDIR)/$(VENV) exported first)"

clean:
	rm -rf build install log out *.egg-info .pytest_cache
	find . -path ./$(VENV) -prune -o -path ./$(VENV_OLDEST) -prune -o \
	  \( -name __pycache__ -o -name '*.nbi' -o -name '*.nbc' \) -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV) $(VENV_OLDEST)
