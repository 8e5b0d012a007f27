# The two entry points: `make demo` (the whole ORPA pipeline, state tier, CPU) and `make test`; `make table`
# builds Table II for both tasks from nothing and writes docs/results.md.
# Both create .venv (Python 3.12, lerobot 0.6) on first use; later runs reuse it.

# The first Python 3.12 that runs (a pyenv shim for a version not selected does not).
PYTHON312 ?= $(shell for p in $$HOME/.pyenv/versions/3.12*/bin/python3.12 $$(command -v python3.12); do \
	$$p -c 'import sys; assert sys.version_info[:2] == (3, 12)' 2>/dev/null && { echo $$p; break; }; done)
VENV := .venv
STAMP := $(VENV)/.installed

.PHONY: demo test quick-demo lint table

$(STAMP): pyproject.toml
	@test -n "$(PYTHON312)" || { echo "Python 3.12 not found: install it or pass PYTHON312=/path/to/python3.12"; exit 1; }
	test -x $(VENV)/bin/python || $(PYTHON312) -m venv $(VENV)
	$(VENV)/bin/pip install -q --upgrade pip
	$(VENV)/bin/pip install -q -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/lerobot-orpa-pipeline

quick-demo: $(STAMP)
	$(VENV)/bin/lerobot-orpa-pipeline --quick=true

# Table II: both tasks' pipelines (demos, base ACT, corrective data, every ORPA and baseline row) and their
# benchmarks at 200 episodes a cell under `none` and every failure condition; each resumes stage by stage.
# Insertion has no T+R row. docs/results.md and the README's picture are what these runs wrote.
TABLE ?= outputs/table
table: $(STAMP)
	$(VENV)/bin/lerobot-orpa-pipeline --task=AlohaTransferCube-v0 --benchmark.n_episodes=200 --output_dir=$(TABLE)/transfer
	$(VENV)/bin/lerobot-orpa-pipeline --task=AlohaInsertion-v0 --orpa.rotation=false --benchmark.n_episodes=200 \
		--output_dir=$(TABLE)/insertion
	MUJOCO_GL=egl $(VENV)/bin/python -m lerobot_orpa.benchmark.report $(TABLE)/transfer/benchmark \
		$(TABLE)/insertion/benchmark > $(TABLE)/results.md
	mv $(TABLE)/results.md docs/results.md
	cp $(TABLE)/transfer/benchmark/success_vs_magnitude.png docs/success_vs_magnitude.png

# ruff's lint and format checks (pyproject.toml [tool.ruff]); `ruff format . && ruff check --fix .` repairs most.
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

# The lint checks, then two pytest-xdist workers, one per core, a test file each at a time (a file's fixtures
# are built once), in collection order (tests/conftest.py puts the longest files first).
test: lint
	MUJOCO_GL=egl HF_HUB_OFFLINE=1 $(VENV)/bin/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder
