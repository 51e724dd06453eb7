# The README's commands. Each target creates or refreshes the local virtual environment,
# builds the Rust core in release mode and installs the package into it, then runs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
EXTRAS := test,mujoco,dask
OUT    ?= results/paper

.PHONY: setup reproduce test test-rust test-python bench clean

setup:
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install -q --upgrade pip "maturin>=1.7,<2"
	@$(VENV)/bin/maturin develop --release --extras $(EXTRAS) -q

reproduce: setup
	$(VENV)/bin/flexjoint reproduce --out $(OUT) --readme README.md

test: setup test-rust test-python

test-rust:
	cargo test -p flexjoint-core --release
	cargo test -p flexjoint-bench --release --lib   # the flat reference loop is the engine, bit for bit

test-python:
	$(PY) -m pytest -q

bench: setup
	$(PY) benches/run.py
	$(PY) benches/long_run.py

clean:
	rm -rf target $(VENV) results
