# The two commands of the README: `make run` (the main job) and `make test`.
# Both create .venv from the machine's python3 and install into it the exact versions of
# requirements.lock (hash-checked), then the project itself; `make lock` regenerates the lock.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
LOCK   := requirements.lock
# The lock tool (uv, installed into .venv by `make lock` only) and the lock's target: one
# universal resolution for every platform, Python 3.11 and newer.
UV_VERSION := 0.13.8
# Debian packages the headless Rerun viewer tests need: Mesa's software Vulkan driver,
# libudev, which the rerun binary links, and Chromium, which loads `quartercar view --web`'s
# page in the web viewer test.
SYSDEPS := mesa-vulkan-drivers libvulkan1 libudev1 chromium
SUDO    := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
APT     := $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get -y -qq --no-install-recommends

.PHONY: run test test-fast lint bench clean sysdeps lock

$(STAMP): pyproject.toml $(LOCK)
	@# Debian's python3 lacks ensurepip until python3-venv is installed; a failed attempt
	@# leaves a .venv without pip, so it is removed before the retry.
	@$(PYTHON) -m venv $(VENV) >/dev/null 2>&1 || { \
	  rm -rf $(VENV); \
	  command -v apt-get >/dev/null || { echo "'$(PYTHON) -m venv' failed and there is no apt-get: install your system's venv package (ensurepip)"; exit 1; }; \
	  echo "'$(PYTHON) -m venv' failed (no ensurepip); installing Debian's python3-venv"; \
	  $(APT) update && $(APT) install python3-venv && $(PYTHON) -m venv $(VENV); }
	@# Every dependency at the lock's version and hash; the project itself on top, without
	@# resolving again (its build backend, setuptools, is in the lock).
	$(BIN)/python -m pip install -q --require-hashes -r $(LOCK)
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e .
	@touch $(STAMP)

# Regenerates requirements.lock from pyproject.toml's ranges (the newest versions within
# them), with the hashes of every file PyPI serves for each pinned version.
lock: $(STAMP)
	$(BIN)/python -m pip install -q uv==$(UV_VERSION)
	$(BIN)/uv pip compile pyproject.toml --extra test --universal --python-version 3.11 \
	  --generate-hashes --custom-compile-command "make lock" -o $(LOCK)

run: $(STAMP)
	$(BIN)/quartercar env
	$(BIN)/quartercar run --vehicle light --road curb --speed 10 --controller passive --out logs/passive-curb-light
	$(BIN)/quartercar run --vehicle heavy --road curb --speed 10 --controller passive --out logs/passive-curb-heavy
	$(BIN)/quartercar reproduce --out logs/reproduce
	$(BIN)/quartercar check logs/passive-curb-light logs/passive-curb-heavy logs/reproduce

# Installs $(SYSDEPS) only when missing; does nothing where they are installed. The package
# lists of a fresh Debian image are empty, so they are fetched before the first install.
sysdeps:
	@command -v dpkg-query >/dev/null && command -v apt-get >/dev/null || { \
	  echo "sysdeps: no dpkg-query/apt-get (not Debian); the headless viewer test needs a Vulkan driver: $(SYSDEPS)"; exit 0; }; \
	missing=""; \
	for p in $(SYSDEPS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	[ -z "$$missing" ] && exit 0; \
	echo "installing Debian packages for the headless viewer tests:$$missing"; \
	if ! ls /var/lib/apt/lists/*_Packages* >/dev/null 2>&1; then $(APT) update; fi; \
	$(APT) install $$missing 2>/dev/null || { $(APT) update && $(APT) install $$missing; }

# ruff's linter and formatter, then mypy on the core, the rig and the controllers
# (configuration in pyproject.toml), before the tests.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test: $(STAMP) sysdeps lint
	$(BIN)/python -m pytest -q -n 2

# The inner loop: every test not marked slow (tests/conftest.py), about 40 s on 2 cores.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 -m "not slow"

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_cli.py
	$(BIN)/python benchmarks/bench_loop.py
	$(BIN)/python benchmarks/bench_controllers.py
	$(BIN)/python benchmarks/bench_logging.py
	$(BIN)/python benchmarks/bench_contact.py
	$(BIN)/python benchmarks/bench_rig.py
	$(BIN)/python benchmarks/bench_reproduce.py
	$(BIN)/python benchmarks/bench_sweep_memory.py
	$(BIN)/python benchmarks/bench_bench.py

clean:
	rm -rf $(VENV) logs/*/ .pytest_cache
