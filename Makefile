# Every target bootstraps the virtual environment when it is missing.
PY      := .venv/bin/python
PIP     := .venv/bin/pip
STAMP   := .venv/.installed
PACKAGES := swarm_interface swarm_robot swarm_sim_node swarm_behaviors feature_aggregator swarm_bags gail_trainer turtlebot_controller swarm_ui ros2_ws
MISSION ?= foraging
ROBOTS  ?= 3

.PHONY: setup browser sim lint test test-all bench bench-setup faults interfaces jazzy colcon clean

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

# The robot-side packages on ROS 2 Jazzy (a TurtleBot 4's distribution) in a venv of their own, pinned by
# requirements-jazzy.txt: no simulator, no trainer. tests/test_controller_jazzy.py runs the controller from it
# against the Kilted simulator; `make test` also runs the robot-side unit tests in it (JAZZY_TEST).
JAZZY_VENV  := build/jazzy-venv
JAZZY_PY    := $(JAZZY_VENV)/bin/python
JAZZY_STAMP := $(JAZZY_VENV)/.installed
ROBOT_PACKAGES := swarm_interface swarm_robot turtlebot_controller

jazzy: $(JAZZY_STAMP)

$(JAZZY_STAMP): requirements-jazzy.txt Makefile
	test -x $(JAZZY_PY) || python3 -m venv $(JAZZY_VENV)
	$(JAZZY_PY) -m pip install -q -r requirements-jazzy.txt
	$(JAZZY_PY) -m pip install -q --no-deps --no-build-isolation $(foreach p,$(ROBOT_PACKAGES),-e ./$(p))
	$(JAZZY_PY) -m pip check
	touch $(JAZZY_STAMP)

# colcon from the package index in a robot's Python of its own, pinned by requirements-colcon.txt: Jazzy's rclpy
# and messages, numpy and colcon-common-extensions, nothing of the project. tests/test_colcon_build.py runs
# `colcon build --packages-up-to turtlebot_controller` with it in a clean workspace and starts the controller.
COLCON_VENV  := build/colcon-venv
COLCON_STAMP := $(COLCON_VENV)/.installed

colcon: $(COLCON_STAMP)

$(COLCON_STAMP): requirements-colcon.txt
	test -x $(COLCON_VENV)/bin/python || python3 -m venv $(COLCON_VENV)
	$(COLCON_VENV)/bin/python -m pip install -q -r requirements-colcon.txt
	$(COLCON_VENV)/bin/python -m pip check
	touch $(COLCON_STAMP)

# Without conftest.py (it loads the Kilted-built test interfaces), so the domain is set here: its own id
# (120-219, apart from conftest's 1-101), localhost discovery. The controller's tests compare with the
# simulator's numpy engine: swarm_sim_node on PYTHONPATH for them only, not installed in the venv.
JAZZY_TEST := env -u LD_LIBRARY_PATH -u _ROS_WHEELS_BOOTSTRAP_COMPLETE -u AMENT_PREFIX_PATH \
	PYTHONPATH=$(CURDIR)/swarm_sim_node ROS_DOMAIN_ID=$$((120 + $$$$ % 100)) ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
	RMW_IMPLEMENTATION=rmw_fastrtps_cpp $(JAZZY_PY) -m pytest -q -p no:cacheprovider --noconftest \
	turtlebot_controller/test swarm_robot/test swarm_interface/test

# ruff over every package and test (ruff.toml); mypy over the pure cores (mypy.ini). Part of `make test`.
TYPED := swarm_robot/swarm_robot swarm_sim_node/swarm_sim_node/engine.py swarm_sim_node/swarm_sim_node/scan.py \
         feature_aggregator/feature_aggregator/features.py feature_aggregator/feature_aggregator/rewards.py \
         feature_aggregator/feature_aggregator/joint_obs.py swarm_behaviors/swarm_behaviors/controller.py \
         swarm_behaviors/swarm_behaviors/commands.py swarm_behaviors/swarm_behaviors/script.py \
         swarm_behaviors/swarm_behaviors/voronoi.py gail_trainer/gail_trainer/config.py swarm_bags/swarm_bags/timebase.py

lint: $(STAMP)
	.venv/bin/ruff check .
	.venv/bin/mypy $(TYPED)

test: $(STAMP) browser $(IFACE_STAMP) lint $(JAZZY_STAMP) $(COLCON_STAMP)
	$(PY) -m pytest -q -m "not slow" -n 2 --dist loadfile
	$(JAZZY_TEST)

test-all: $(STAMP) browser $(IFACE_STAMP) lint $(JAZZY_STAMP) $(COLCON_STAMP)
	$(PY) -m pytest -q -n 2 --dist loadfile
	$(JAZZY_TEST)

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
