# Two commands set everything up on a fresh machine: `make run` and `make test`.
# Both create .venv if it is missing and install the package with its dependencies into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= results
JOBS   ?= 2
CI_MESH ?= 8

.PHONY: run test bench reproduce ci-matrix clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/gripcomfort run --matrix --out $(OUT) --jobs $(JOBS)

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python -m bench --out bench/results.json

reproduce: $(STAMP)
	$(BIN)/gripcomfort run --matrix --mesh-size 5 --out $(OUT)/reproduce --jobs $(JOBS)

# CI: the whole 60-case matrix at the coarse mesh, Tables 7-8 beside the paper's, and the check
# that those tables were computed from that dataset (tests/ci).
ci-matrix: $(STAMP)
	$(BIN)/gripcomfort run --matrix --mesh-size $(CI_MESH) --out $(OUT)/ci --jobs $(JOBS)
	cat $(OUT)/ci/stats/stats.md
	GRIPCOMFORT_CI_RESULTS=$(OUT)/ci $(BIN)/python -m pytest -q tests/ci

clean:
	rm -rf $(VENV) build dist *.egg-info
