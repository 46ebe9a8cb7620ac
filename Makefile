# Two commands: `make demo` (run a scene in both engines and print the comparison) and `make test` (the suite).
# Both install the Debian packages they need first (as root; otherwise they print the sudo line to run).
PY := /usr/bin/python3
DEBS := yade lammps python3-numpy python3-scipy python3-matplotlib python3-pytest python3-tqdm python3-hypothesis python3-distributed python3-vtk9 python3-pil ffmpeg python3-venv python3-pip python3-setuptools xvfb
PYTEST_ARGS ?=

.PHONY: setup demo test test-fast reproduce bench
setup:
	@missing=$$(for p in $(DEBS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing Debian packages:" $$missing; \
	    apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $$missing; \
	  else \
	    echo "missing Debian packages; run: sudo apt-get install -y" $$missing; exit 1; \
	  fi; \
	fi

# The demo grows its seeds until its rows are decided and prints the table, what it decided and what it cost
# (compare/crossval/demo.py). Exit 3 (a row still inconclusive when its budget is spent) is a verdict, not a
# failure of the demo; 1 (disagree) and 2 (bad input) fail.
demo: setup
	$(PY) -m compare demo || [ $$? -eq 3 ]

test: setup
	$(PY) -m pytest tests -q -ra $(PYTEST_ARGS)

test-fast: setup
	$(PY) -m pytest tests -q -m "not slow and not yade"

reproduce: setup
	$(PY) -m compare reproduce --out reproduction

# LAMMPS (Debian's lmp) is the third engine (python3 -m compare lammps run) and the benchmark's speed peer: in DEBS.
bench: setup
	$(PY) -m compare bench --out bench
