# The project's commands. Every target runs inside ros_ws/env.sh (venv, colcon install,
# loopback DDS, a fresh ROS_DOMAIN_ID per run).
.PHONY: setup test demo lint bench check-loopback clean

setup:
	@bash scripts/setup.sh

test: setup
	@bash scripts/run_tests.sh

demo: setup
	@bash scripts/demo.sh

lint: setup
	@bash -c 'source ros_ws/env.sh && ruff check .'

bench: setup
	@bash scripts/run_benchmarks.sh

# Developer check (needs tcpdump, not in CI): no packet of a two-process exchange leaves loopback.
check-loopback: setup
	@bash scripts/check_loopback.sh

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log ros_ws/colcon_build.log
