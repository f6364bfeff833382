# The project's commands. Every target runs inside ros_ws/env.sh (venv, colcon install,
# loopback DDS, a fresh ROS_DOMAIN_ID per run).
.PHONY: setup test demo results lint bench bench-peers faults robots check-loopback clean

setup:
	@bash scripts/setup.sh

test: setup
	@bash scripts/run_tests.sh

# Writes only under runs/ (runs/demo: bags, table, plots, videos).
demo: setup
	@bash scripts/demo.sh

# The README's Results section and docs/results/ from the last make demo (tracked files change).
results: setup
	@bash -c 'source ros_ws/env.sh && python scripts/publish_results.py $${DEMO_OUT:-runs/demo}'

lint: setup
	@bash -c 'source ros_ws/env.sh && ruff check .'

bench: setup
	@bash scripts/run_benchmarks.sh

# Our step against PlaCo's DynamicsSolver on one matched problem; installs PlaCo into .venv-peers/
# (requirements/peers.txt) first.
bench-peers: setup
	@bash -c 'source ros_ws/env.sh && python tests/bench/bench_peers.py --install'

# The fault-injection suite alone (also part of make test); prints the table of fault classes
# and outcomes.
faults: setup
	@bash -c 'set -o pipefail; unset ROS_DOMAIN_ID; source ros_ws/env.sh && python -m pytest \
	  tests/faults -q -s -rf -p no:cacheprovider 2>&1 | grep -E "^\||^FAILED|passed|failed|error"'

# The other robots' results tables (Unitree G1, PAL's Talos: every scenarios/<robot> file with
# each formulation, lockstep, in-process); runs under runs/robots/<robot>/, each table printed
# and in its results.md.
robots: setup
	@bash -c 'source ros_ws/env.sh && for r in g1 talos; do \
	  python scripts/robot_results.py scenarios/$$r --out runs/robots/$$r || exit 1; done'

# Developer check (needs tcpdump, not in CI): no packet of a two-process exchange leaves loopback.
check-loopback: setup
	@bash scripts/check_loopback.sh

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log ros_ws/colcon_build.log
