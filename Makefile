# One name for each of the README's commands. `make check` is the whole test suite.
PYTHON ?= python3

.PHONY: check rust-check py-check ros-env ros-check ros-bench fmt demo bench docs-config fuzz soak

# The ROS 2 environment of the live tests (ros/build-env.sh): a CPython 3.12 interpreter.
ROS_PYTHON ?=
ROS_VENV := .venv-ros

check: rust-check py-check ros-check

rust-check:
	cargo fmt --all --check
	cargo clippy --workspace --all-targets -- -D warnings
	cargo test -p sievemcl
	RUSTDOCFLAGS="-D warnings" cargo doc -p sievemcl --no-deps

py-check:
	$(PYTHON) -m ruff check python tests ros tools
	$(PYTHON) -m ruff format --check python tests ros tools
	$(PYTHON) -m mypy.stubtest sievemcl._core --allowlist tests/stubtest_allowlist.txt
	$(PYTHON) -m pytest -q --ignore=tests/ros/live

# .venv-ros: ROS 2 Jazzy from PyPI, tf2_msgs, nav2_msgs and bond generated, sievemcl installed,
# the ament package ros/sievemcl_ros colcon-built into .venv-ros/colcon/install; cached
# (~/.cache/sievemcl/ros), rebuilt only when its inputs change. Fails, never skips.
ros-env:
	ROS_PYTHON=$(ROS_PYTHON) bash ros/build-env.sh

# The ROS tests in .venv-ros with the colcon-installed package sourced (as `source
# install/setup.bash` on a robot), the live ones inside a private network namespace (loopback
# only).
ROS_SETUP := $(ROS_VENV)/colcon/install/setup.sh
ros-check: ros-env
	unshare -n sh -c 'ip link set lo up && . $(ROS_SETUP) && exec env \
	  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST CI=$${CI:-true} \
	  $(ROS_VENV)/bin/python -m pytest -q tests/ros'

# scan arrival -> map -> odom latency at 2000 particles, likelihood field, 60 beams: idle, then
# with another process spinning on one core (ros/latency_bench.py --load).
ros-bench: ros-env
	unshare -n sh -c 'ip link set lo up && . $(ROS_SETUP) && exec env \
	  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(ROS_VENV)/bin/python ros/latency_bench.py \
	  --load both'

fmt:
	cargo fmt --all
	$(PYTHON) -m ruff format python tests ros tools
	$(PYTHON) -m ruff check --fix python tests ros tools

bench:
	cargo bench -p sievemcl

# The fuzz targets of tests/test_fuzz.py for a long run, coverage-guided (atheris) where it
# installs, else the suite's mutations; FUZZ_SECONDS per target (default 60). Every file reader
# (maps, parameter files, CARMEN and Wean Hall logs and maps, ROS 1 and ROS 2 bags, TUM files,
# worlds) starts from the real files and issue 28's cases. Reports cases per second and every
# failure found (tools/fuzz.py).
FUZZ_SECONDS ?= 60
fuzz:
	$(PYTHON) tools/fuzz.py --seconds $(FUZZ_SECONDS)

# One hour of the localizer over a looped simulated log (tools/soak.py): RSS and latency every
# 10 s to soak-out/soak.csv and soak.png; fails on RSS growth > 5 % or CPU-time p99 drift > 20 %.
# SOAK_SECONDS=60 make soak for a short run.
soak:
	$(PYTHON) tools/soak.py

# docs/config.md's parameter tables, generated from the core's key table.
docs-config:
	$(PYTHON) -c "import pathlib, sievemcl.config as c; p = pathlib.Path('docs/config.md'); p.write_text(c.render_docs(p.read_text()))"
