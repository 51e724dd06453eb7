# The README's commands. Each target creates or refreshes the local virtual environment,
# builds the Rust core in release mode and installs the package into it, then runs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
EXTRAS := test,mujoco,dask
OUT    ?= results/paper
WHEELS := target/wheels
WHEEL_VENV := target/wheel-venv

.PHONY: setup reproduce test test-rust test-python test-types test-wheel bench clean

setup:
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install -q --upgrade pip "maturin>=1.7,<2"
	@$(VENV)/bin/maturin develop --release --extras $(EXTRAS) -q

reproduce: setup
	$(VENV)/bin/flexjoint reproduce --out $(OUT) --readme README.md

test: setup test-rust test-python test-types test-wheel

test-rust:
	cargo test -p flexjoint-core --release
	cargo test -p flexjoint-bench --release --lib   # the flat reference loop is the engine, bit for bit

test-python:
	$(PY) -m pytest -q

# The type stubs of the compiled module (python/flexjoint/_core.pyi) against the module itself.
test-types:
	$(PY) -m mypy.stubtest flexjoint._core

# The package as a user gets it: the wheel, installed into a fresh virtual environment without
# extras, checked from a folder outside the checkout (tests/check_wheel.py).
test-wheel: setup
	rm -rf $(WHEELS) $(WHEEL_VENV)
	$(VENV)/bin/maturin build --release -q -o $(WHEELS)
	$(PYTHON) -m venv $(WHEEL_VENV)
	$(WHEEL_VENV)/bin/python -m pip install -q $(WHEELS)/flexjoint-*.whl
	$(WHEEL_VENV)/bin/python tests/check_wheel.py

bench: setup
	$(PY) benches/run.py
	$(PY) benches/long_run.py

clean:
	rm -rf target $(VENV) results
