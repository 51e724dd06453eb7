# The README's commands. Each target creates or refreshes the local virtual environment,
# builds the Rust core in release mode and installs the package into it, then runs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
EXTRAS := test,mujoco,dask
OUT    ?= results/paper
WHEELS := target/wheels
WHEEL_VENV := target/wheel-venv

.PHONY: setup reproduce test test-rust test-c test-embedded test-python test-types test-wheel c-examples bench clean

# The C ABI (crates/flexjoint-c) and its examples, built with the system C and C++ compilers.
CC       ?= cc
CXX      ?= c++
CLIB     := target/release/libflexjoint.a
CINCLUDE := crates/flexjoint-c/include
CBUILD   := target/c
# What the Rust static library needs from the system (cargo rustc --print native-static-libs).
CLIBS    := -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc

setup:
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@$(PY) -m pip install -q --upgrade pip "maturin>=1.7,<2"
	@$(VENV)/bin/maturin develop --release --extras $(EXTRAS) -q

reproduce: setup
	$(VENV)/bin/flexjoint reproduce --out $(OUT) --readme README.md

test: setup test-rust test-embedded test-c test-python test-types test-wheel

test-rust:
	cargo test -p flexjoint-core --release
	cargo test -p flexjoint-core --release --features parallel --test batch --test chain   # rows on 1, 2 and 4 threads
	cargo test -p flexjoint-bench --release --lib   # the flat reference loop is the engine, bit for bit

# The core without std, as on a microcontroller, and the paper's run in both builds: the same
# bits in every period (the crate's own sin, cos and tanh; docs/deploy.md, "std and no_std").
BITS := target/paper_run_bits.std
test-embedded:
	cargo build -p flexjoint-core --no-default-features --release
	rm -f $(BITS)
	cargo run -q --release -p flexjoint-core --example paper_run_bits -- $(BITS)
	cargo run -q --release -p flexjoint-core --example paper_run_bits --no-default-features -- $(BITS)

c-examples:
	cargo build -p flexjoint-c --release
	@mkdir -p $(CBUILD)
	$(CC) -std=c99 -O2 -Wall -Wextra -I$(CINCLUDE) examples/c/closed_loop.c $(CLIB) $(CLIBS) -o $(CBUILD)/closed_loop
	$(CXX) -std=c++17 -O2 -Wall -Wextra -I$(CINCLUDE) -Iexamples/cpp examples/cpp/test_flexjoint.cpp $(CLIB) $(CLIBS) -o $(CBUILD)/test_flexjoint_cpp

# The ABI's own tests (panics, null pointers, sizes, no allocation, the header not stale), the
# C closed loop (compared bit for bit with flexjoint.Controller.step by tests/test_c_abi.py)
# and the C++ wrapper and ros2_control-shaped adapter.
test-c: c-examples
	cargo test -p flexjoint-c --release
	$(CBUILD)/closed_loop scenarios/paper/proposed_both.toml $(CBUILD)/closed_loop.csv 2.0
	$(CBUILD)/test_flexjoint_cpp scenarios/paper/proposed_both.toml

test-python:
	$(PY) -m pytest -q

# The type stubs of the compiled module (python/flexjoint/_core.pyi) against the module itself.
test-types:
	$(PY) -m mypy.stubtest flexjoint._core

# The package as a user gets it: the wheel, installed into a fresh virtual environment without
# extras, checked from a folder outside the checkout (tests/check_wheel.py). Built for the
# interpreter `setup` built for (the wheel is abi3, for any CPython >= 3.11): pyo3's build
# depends on which interpreter, so with the same one cargo reuses setup's build.
test-wheel: setup
	rm -rf $(WHEELS) $(WHEEL_VENV)
	$(VENV)/bin/maturin build --release -q -i $(PY) -o $(WHEELS)
	$(PYTHON) -m venv $(WHEEL_VENV)
	$(WHEEL_VENV)/bin/python -m pip install -q $(WHEELS)/flexjoint-*.whl
	$(WHEEL_VENV)/bin/python tests/check_wheel.py

# The chain rows time Pinocchio's ABA in C++ (benches/pinocchio_aba.cpp, against the pin wheel of
# the test extras): it needs Eigen's headers (Debian: libeigen3-dev) and urdfdom's, which the
# wheel links but does not ship. Without them run.py times pinocchio.aba from Python and says so.
bench: setup
	@test -f /usr/include/eigen3/Eigen/Core || echo "make bench: Eigen's headers are missing (apt-get install libeigen3-dev): Pinocchio's ABA will be timed through its Python binding"
	@$(PY) -m pip install -q "cmeel-urdfdom-headers==3.0.0"
	$(PY) benches/run.py
	$(PY) benches/long_run.py

clean:
	rm -rf target $(VENV) results
