# Two commands on a fresh machine: `make demo` and `make test`.
# Both create .venv, pip-install voxwalk with its dependencies, and apt-get the few Debian
# libraries Open3D needs (only when they are missing).

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
DEBS   := libusb-1.0-0 libvulkan1 mesa-vulkan-drivers
JOBS   ?= 2

.PHONY: demo test deps venv clean bench

deps:
	@missing=""; for p in $(DEBS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "apt-get install:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing >/dev/null; \
	fi

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	touch $(STAMP)

venv: deps $(STAMP)

test: venv
	$(PY) -m pytest -q -n $(JOBS) --dist loadfile tests

demo: venv
	bash scripts/demo.sh $(PY) demo-output

bench: venv
	for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

clean:
	rm -rf $(VENV) demo-output
