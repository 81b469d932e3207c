# Every target bootstraps the virtual environment when it is missing.
PY      := .venv/bin/python
PIP     := .venv/bin/pip
STAMP   := .venv/.installed
PACKAGES := swarm_sim_node swarm_behaviors feature_aggregator swarm_bags gail_trainer turtlebot_controller swarm_ui ros2_ws
MISSION ?= foraging
ROBOTS  ?= 3

.PHONY: setup browser sim test test-all bench bench-setup faults interfaces clean

setup: $(STAMP)

$(STAMP): requirements.txt requirements.lock
	test -x $(PY) || python3 -m venv .venv
	$(PIP) install -q torch==2.13.0
	$(PIP) install -q -c requirements.lock -r requirements.txt
	$(PIP) install -q --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e ./$(p))
	$(PIP) check
	touch $(STAMP)

# The browser tests drive Debian's chromium (Playwright with executable_path): installed here when missing.
browser:
	@command -v chromium >/dev/null || { apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q chromium; }

sim: $(STAMP)
	.venv/bin/swarmgail sim --mission $(MISSION) --robots $(ROBOTS)

# Message packages the tests need under their real names (irobot_create_msgs' hazard messages),
# generated from tests/interfaces with the pip ament_cmake/rosidl toolchain; conftest.py puts
# build/interfaces/install on the paths. Never committed, never installed on a robot.
IFACE_SRC   := $(wildcard tests/interfaces/*/CMakeLists.txt tests/interfaces/*/package.xml tests/interfaces/*/msg/*.msg)
IFACE_STAMP := build/interfaces/install/.built

interfaces: $(IFACE_STAMP)

$(IFACE_STAMP): $(STAMP) requirements-interfaces.txt $(IFACE_SRC)
	$(PIP) install -q -r requirements-interfaces.txt
	rm -rf build/interfaces
	for pkg in tests/interfaces/*/; do \
	  name=$$(basename $$pkg); mkdir -p build/interfaces/build/$$name && \
	  AMENT_PREFIX_PATH=$(CURDIR)/.venv cmake -S $$pkg -B build/interfaces/build/$$name -DBUILD_TESTING=OFF \
	    -DCMAKE_PREFIX_PATH=$(CURDIR)/.venv -DPython3_EXECUTABLE=$(CURDIR)/$(PY) \
	    -DCMAKE_INSTALL_PREFIX=$(CURDIR)/build/interfaces/install > build/interfaces/$$name.log && \
	  cmake --build build/interfaces/build/$$name -j2 >> build/interfaces/$$name.log && \
	  cmake --install build/interfaces/build/$$name >> build/interfaces/$$name.log || \
	  { tail -30 build/interfaces/$$name.log; exit 1; }; \
	done
	touch $@

test: $(STAMP) browser $(IFACE_STAMP)
	$(PY) -m pytest -q -m "not slow" -n 2 --dist loadfile

test-all: $(STAMP) browser $(IFACE_STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile

# VMAS, the simulator baseline, gets its own venv: it pulls the old `gym`, which breaks `imitation`.
BENCH_VENV  := build/bench-venv
BENCH_PY    := $(BENCH_VENV)/bin/python
BENCH_STAMP := $(BENCH_VENV)/.installed

bench-setup: $(BENCH_STAMP)

$(BENCH_STAMP): benchmarks/vmas-requirements.txt Makefile
	test -x $(BENCH_PY) || python3 -m venv $(BENCH_VENV)
	$(BENCH_PY) -m pip install -q --upgrade "pip<26"
	$(BENCH_PY) -m pip install -q torch==2.13.0
	$(BENCH_PY) -m pip install -q -r benchmarks/vmas-requirements.txt
	$(BENCH_PY) -m pip check
	touch $(BENCH_STAMP)

bench: $(STAMP) $(BENCH_STAMP) browser
	BENCH_VENV_PYTHON=$(CURDIR)/$(BENCH_PY) $(PY) benchmarks/run.py

# The fault-injection figures of issue 10 alone (also part of `make bench`), merged into build/bench.json:
# command bursts, busy domain, orphans and /dev/shm (faults), kill-and-resume (faults_resume), 100 robots (faults_load).
faults: $(STAMP)
	$(PY) benchmarks/run.py --only faults faults_resume faults_load

clean:
	rm -rf .venv build
