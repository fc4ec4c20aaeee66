# reward-curriculum: every target installs what it needs into .venv first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
# The CPU build of torch. On machines whose default index serves CUDA wheels, add
#   TORCH_INDEX=--index-url=https://download.pytorch.org/whl/cpu
TORCH ?= torch==2.13.0
TORCH_INDEX ?=
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl

.PHONY: venv demo test test-slow bench wheel-test mutants results lint format docs docs-check animations clean

venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml Makefile
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q $(TORCH_INDEX) "$(TORCH)"
	$(PIP) install -q -e ".[agents,dev,report,slurm]"
	$(PY) -c "import torch, sys; sys.exit('CUDA torch build installed' if torch.version.cuda else 0)"
	touch $@

demo: venv
	$(PY) -m rc_agents.experiments.demo

# pytest exits 5 when it collects nothing: an empty selection must not pass. The fast suite runs on
# TEST_WORKERS processes (pytest-xdist; `auto`: one a core, `0`: in this process). The docs extra
# too: tests/test_docs.py reads the API pages' names with griffe.
TEST_WORKERS ?= auto
test: $(VENV)/.docs-installed
	$(PY) -m pytest -q -n $(TEST_WORKERS) -m "not slow and not benchmark" --benchmark-disable; \
	  rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected" >&2; exit 1; fi; exit $$rc

test-slow: $(VENV)/.docs-installed
	$(PY) -m pytest -q -m slow --benchmark-disable

# The benchmarks, with the bench extra (SBX and JAX for tests/benchmarks/test_sbx_speed.py; the fast
# gate never installs it). Run them on idle cores.
$(VENV)/.bench-installed: $(VENV)/.installed
	$(PIP) install -q -e ".[bench]"
	touch $@

bench: $(VENV)/.bench-installed
	$(PY) -m pytest -q -m benchmark tests/benchmarks --benchmark-columns=mean,stddev,ops,rounds

# `python -m build` (sdist + wheel) in a temporary copy of the tree, the wheel's files checked, the
# wheel installed with [agents,highway] into a fresh venv outside the checkout (the same torch as
# .venv's) and used there: one env of every family, `--help` of both agents, the standalone/ agents.
wheel-test: venv
	$(PIP) install -q "build>=1.2"
	$(PY) scripts/wheel_test.py --torch "$(TORCH)" --torch-index "$(TORCH_INDEX)"

# Targeted mutation testing: each bug listed in scripts/mutants.py must fail the tests named beside
# it (applied one at a time in a temporary git worktree of HEAD). Not part of `make test`: run it
# before a release and after changing a test that guards one (a few minutes).
mutants: venv
	$(PY) scripts/mutants.py

# The published results: tables, figures and report.md from the committed runs of each results
# folder (docs/results, highway, own-reward, ablations), the tables each README quotes brought up
# to date. tests/test_results.py reads these commands and checks that they regenerate the tables.
results: venv
	$(PY) -m rc_agents.experiments.report docs/results/runs --out docs/results --quote-in docs/results/README.md
	$(PY) -m rc_agents.experiments.report docs/results/highway/runs --out docs/results/highway --window 10000 --quote-in docs/results/highway/README.md
	$(PY) -m rc_agents.experiments.report docs/results/own-reward/runs --out docs/results/own-reward --window 10000 --quote-in docs/results/own-reward/README.md
	$(PY) -m rc_agents.experiments.report docs/results/ablations/runs --out docs/results/ablations --quote-in docs/results/ablations/README.md

lint: venv
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/ruff check .

format: venv
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

# The docs site (mkdocs.yml) from docs/ and the README into site/. Strict: a broken link or anchor,
# a missing image, a page left out of the nav or a docstring that fails to render fails the build.
# (NO_MKDOCS_2_WARNING: Material prints an end-of-life notice on every build.)
$(VENV)/.docs-installed: $(VENV)/.installed
	$(PIP) install -q -e ".[docs]"
	touch $@

docs: $(VENV)/.docs-installed
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

# The built site opened in headless Chromium (Debian's, installed if missing): screenshots of the
# home page and an env page, every image they show fetched, the search answering. Not run by CI.
docs-check: docs
	command -v chromium >/dev/null || (apt-get update -qq && apt-get install -y -qq chromium)
	$(PY) scripts/docs_check.py site --out build/docs-check

# One animation of every registered ID into docs/img/envs/ (committed; not run by CI).
animations: venv
	$(PY) scripts/animations.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .benchmarks *.egg-info
