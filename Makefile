# organoid -- one-command set-up, demo, tests and figures on Debian bookworm.
# `make demo` and `make test` install whatever is missing first (scripts/setup.sh); the
# targets that run the workflow (and `make test`, whose suite dry-runs it) add Snakemake.

PY      := .venv/bin/python
# Open MPI refuses to run as root without these flags (CI and the dev machines run as root).
MPIRUN  := mpirun $(if $(filter 0,$(shell id -u)),--allow-run-as-root,) --oversubscribe -n 2
PYTEST  := -m pytest -p no:cacheprovider --color=no
# the serial tier on 2 processes (pytest-xdist); whole files per process, so that a module's
# fixtures (FE branches, meshes) are computed once
XDIST   := -n 2 --dist loadfile
JOBS    ?= 2
# the studies as one Snakemake workflow (workflow/Snakefile, docs/workflow.md)
SNAKE   := snakemake --profile workflow/profiles/local -j $(JOBS)

.PHONY: setup setup-workflow demo test test-serial test-mpi test-slow figures figures-linear \
        figures-postbuckling figures-beyond figures-extensions readme docs bench bench-quick clean

setup:
	@bash scripts/setup.sh

setup-workflow:
	@bash scripts/setup.sh --workflow

demo: setup
	$(PY) -m organoid demo --out out/demo

# Default test run: the serial suite, then the tests marked `mpi` again on 2 MPI ranks.
test: setup-workflow
	$(PY) $(PYTEST) -q $(XDIST)
	$(MPIRUN) $(PY) $(PYTEST) -q -m "mpi and not slow" tests

test-serial: setup-workflow
	$(PY) $(PYTEST) -q $(XDIST)

# every finite-element test on 2 MPI ranks
test-mpi: setup
	$(MPIRUN) $(PY) $(PYTEST) -q -m "fem and not slow" tests

# Long checks: full cross-validation grid, fine meshes, post-buckling onsets.
test-slow: setup
	$(PY) $(PYTEST) -q $(XDIST) -m slow

# Every study, summary, figure and docs table, as the workflow's jobs (-j JOBS at once); the
# workflow reruns only what is missing or older than its inputs
figures: setup-workflow
	$(SNAKE) all

# write the measured tables (paper/figures/*) into the docs pages, the answer past the
# threshold (paper/findings.py: findings.json and its figures from the runs; the morphology
# map from findings.json) into its page and the README, and the README's commands with what they print now
readme: setup
	$(PY) paper/findings.py
	$(PY) paper/fig_morphology_map.py
	$(PY) paper/update_readme.py

# the documentation site (docs/_build/html), warnings as errors, the demos executed
docs: setup
	$(PY) -m sphinx -W --keep-going -b html docs docs/_build/html

figures-linear: setup-workflow
	$(SNAKE) linear

figures-postbuckling: setup-workflow
	$(SNAKE) postbuckling

# Past the threshold: arclength branches, stability, events, Koiter, the grid, the
# refinement study (one job per case)
figures-beyond: setup-workflow
	$(SNAKE) beyond

# Other tissues and growth laws: generalised Stroh, FE cross-validation, phase map
figures-extensions: setup-workflow
	$(SNAKE) extensions

bench: setup
	$(PY) benchmarks/targets.py
	$(PY) benchmarks/stroh.py
	$(PY) benchmarks/stroh_general.py
	$(PY) benchmarks/map.py
	$(PY) benchmarks/fem.py
	$(PY) benchmarks/stability.py
	$(PY) benchmarks/sphere.py
	$(PY) benchmarks/sphere_fe.py
	$(PY) benchmarks/beyond.py
	$(PY) benchmarks/relax.py --resolution both
	$(PY) benchmarks/relax.py --resolution both --from-loss
	$(PY) benchmarks/test_suite.py
	$(PY) benchmarks/profile.py

# the quick targets only (one Stroh threshold, check-threshold), with their table
bench-quick: setup
	$(PY) benchmarks/targets.py --quick

clean:
	rm -rf out .pytest_cache .snakemake workflow/.done docs/_build docs/auto_demos docs/_generated docs/cli.md docs/api.md
