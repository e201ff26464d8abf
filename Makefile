# wbosc developer entry points. Every target sets up the virtualenv first if needed.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# mypy reads the package through links named as it is imported (pyproject.toml [tool.mypy])
TYPED  := $(VENV)/typecheck/wbosc
SKILL  ?= yaml_skills/reach.yaml
# Bytecode kept in the venv, out of the source tree: on machines that set PYTHONDONTWRITEBYTECODE
# (an empty value lets Python write it), each of the ~160 Python processes the suite starts would
# otherwise compile the wbosc modules it imports again (104 of them for `wbosc validate`).
export PYTHONPYCACHEPREFIX := $(abspath $(VENV))/pycache
export PYTHONDONTWRITEBYTECODE :=

.PHONY: install run test test-slow lint bench clean

install: $(STAMP)

# The browser tests drive Debian's Chromium (never a downloaded browser): install it if missing.
$(VENV)/.chromium: | $(STAMP)
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium for the browser tests"; \
	  SUDO=$$( [ "$$(id -u)" = 0 ] || echo sudo ); \
	  { $$SUDO apt-get update -q && $$SUDO apt-get install -y -q --no-install-recommends chromium; } || \
	  { echo "error: could not install Debian's chromium, which the browser tests need" >&2; exit 1; }; }
	@touch $@

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	$(BIN)/python -m wbosc.primitives.kernel_warm_up
	touch $(STAMP)

run: install
	$(BIN)/wbosc run $(SKILL)

$(TYPED): | $(STAMP)
	mkdir -p $@
	for folder in controller primitives behaviors gui; do ln -sfn "$(CURDIR)/$$folder" $@/$$folder; done

test: install $(VENV)/.chromium $(TYPED)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/python -m wbosc.primitives.kernel_warm_up  # ~1 s; after a kernel edit, compiles once for every test process
	$(BIN)/python -m pytest -q -n 2 --dist loadfile

# The slow tier (tests marked slow: each op flooded for 30 s, every kernel compiled from an empty
# numba cache, the sweep on a Ray cluster; ~16 minutes), which CI runs after `make test`.
test-slow: install
	$(BIN)/python -m pytest -q -m slow

lint: install $(TYPED)
	$(BIN)/ruff check .
	$(BIN)/mypy

bench: install
	$(BIN)/wbosc bench

clean:
	rm -rf $(VENV) runs .pytest_cache
