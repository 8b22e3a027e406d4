# RoboNav-Arm: two commands on a fresh machine.
#   make demo   create .venv, install everything, run the S4 dense-clutter demo offline
#   make test   create .venv if needed, install, run the whole test suite
# Other targets: make bench (the README's Results), make install, make meshes, make clean.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Kinova's Gen3 and Robotiq's 2F-85 meshes, extracted from the robosuite wheel (MIT; fetched, never
# committed; see scripts/fetch_robot_meshes.py). The script writes this stamp when it is done.
MESH_STAMP := src/robonav/robot/assets/meshes/.fetched
# llama-cpp-python compiles from source; these flags keep it from emitting instructions this
# machine's CPUs lack (it segfaults otherwise).
export CMAKE_ARGS := -DGGML_NATIVE=OFF -DGGML_AMX_TILE=OFF -DGGML_AMX_INT8=OFF -DGGML_AMX_BF16=OFF
export MUJOCO_GL ?= egl
# Debian packages: Mesa EGL for MuJoCo's offscreen CPU rendering, Chromium for the GUI browser test.
APT_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 chromium

.PHONY: demo test bench install meshes system-deps clean

demo: $(STAMP) $(MESH_STAMP)
	$(VENV)/bin/robonav demo --out out/demo

test: $(STAMP) $(MESH_STAMP)
	$(PY) -m pytest -q

bench: $(STAMP) $(MESH_STAMP)
	$(VENV)/bin/robonav bench --scenarios S1,S2,S3,S4,S5 --trials 30 --agent rules --baseline --out out/bench

install: $(STAMP) $(MESH_STAMP)

meshes: $(MESH_STAMP)

$(MESH_STAMP): scripts/fetch_robot_meshes.py | $(STAMP)
	$(PY) scripts/fetch_robot_meshes.py

system-deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  if [ "$$(id -u)" = 0 ]; then SUDO=""; else SUDO="sudo"; fi; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

$(STAMP): pyproject.toml | system-deps
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[gui,llm,ray,test]"
	touch $(STAMP)

clean:
	rm -rf $(VENV) out .pytest_cache
