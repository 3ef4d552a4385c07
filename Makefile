# The two commands of the README: `make run` (the main job) and `make test`.
# Both create .venv from the machine's python3 and install the project into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
# Debian packages the headless Rerun viewer test needs (Mesa's software Vulkan driver).
SYSDEPS := mesa-vulkan-drivers libvulkan1
SUDO    := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: run test bench clean sysdeps

$(STAMP): pyproject.toml
	@$(PYTHON) -m venv $(VENV) 2>/dev/null || { \
	  echo "python3 -m venv failed; installing Debian's python3-venv"; \
	  $$( [ "$$(id -u)" = 0 ] || echo sudo ) apt-get update -qq && \
	  $$( [ "$$(id -u)" = 0 ] || echo sudo ) apt-get install -y -qq python3-venv && \
	  $(PYTHON) -m venv $(VENV); }
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test]'
	@touch $(STAMP)

run: $(STAMP)
	$(BIN)/quartercar run --vehicle light --road curb --speed 10 --controller passive --out logs/passive-curb-light
	$(BIN)/quartercar run --vehicle heavy --road curb --speed 10 --controller passive --out logs/passive-curb-heavy
	$(BIN)/quartercar reproduce --out logs/reproduce

# Installs $(SYSDEPS) only when missing; does nothing where they are installed.
sysdeps:
	@missing=""; \
	for p in $(SYSDEPS); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages for the headless viewer test:$$missing"; \
	  export DEBIAN_FRONTEND=noninteractive; \
	  $(SUDO) apt-get install -y -qq --no-install-recommends $$missing || \
	  { $(SUDO) apt-get update -qq && $(SUDO) apt-get install -y -qq --no-install-recommends $$missing; }; \
	fi

test: $(STAMP) sysdeps
	$(BIN)/python -m pytest -q -n 2

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_loop.py
	$(BIN)/python benchmarks/bench_controllers.py
	$(BIN)/python benchmarks/bench_logging.py
	$(BIN)/python benchmarks/bench_contact.py
	$(BIN)/python benchmarks/bench_reproduce.py

clean:
	rm -rf $(VENV) logs/*/ .pytest_cache
