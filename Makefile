# wbosc developer entry points. Every target sets up the virtualenv first if needed.
VENV   ?= .venv
PYTHON ?= python3
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
SKILL  ?= yaml_skills/reach.yaml

.PHONY: install run test bench clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	touch $(STAMP)

run: install
	$(BIN)/wbosc run $(SKILL)

test: install
	$(BIN)/python -m pytest -q

bench: install
	$(BIN)/wbosc bench

clean:
	rm -rf $(VENV) runs .pytest_cache
