# swaqjax: every target that needs the venv builds it first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
ROBOT ?= go1
METHOD ?= swaq
PRESET ?= paper
ENVS ?=
ITERS ?=
SEED ?= 0
SEEDS ?=
RUN ?=

# SEEDS="0 1 2": one run per seed in one program (runs/RUN_s0, runs/RUN_s1, ...) instead of SEED
TRAIN_ARGS := --robot $(ROBOT) --method $(METHOD) --preset $(PRESET) $(if $(SEEDS),--seeds $(SEEDS),--seed $(SEED)) \
	$(if $(ENVS),--num-envs $(ENVS)) $(if $(ITERS),--iterations $(ITERS)) $(if $(RUN),--run $(RUN))
# eval and resume name a run: RUN=NAME (a directory under runs/)
NEED_RUN = $(if $(RUN),,$(error RUN=NAME is needed: the name of a run under runs/ (here: $(or $(notdir $(wildcard runs/*)),none yet))))
# complexity: every method unless METHOD=... is given on the command line
COMPLEXITY_ARGS := --robot $(ROBOT) $(if $(filter command line,$(origin METHOD)),--method $(METHOD))

.PHONY: setup train resume eval complexity tensorboard test assets bench lint clean

$(BIN)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e ".[test]"
	touch $@

setup: $(BIN)/.installed

train: setup
	$(BIN)/python -m swaqjax.train $(TRAIN_ARGS)

resume: setup
	$(NEED_RUN)$(BIN)/python -m swaqjax.train --resume --run $(RUN) $(if $(ITERS),--iterations $(ITERS)) \
		$(if $(SEEDS),--seeds $(SEEDS))

eval: setup
	$(NEED_RUN)$(BIN)/python -m swaqjax.eval --run $(if $(filter runs/%,$(RUN)),$(RUN),runs/$(RUN))

complexity: setup
	$(BIN)/python -m swaqjax.complexity $(COMPLEXITY_ARGS)

tensorboard: setup  # the viewer is not a dependency: installed on first use
	$(BIN)/python -c "import tensorboard" 2>/dev/null || $(BIN)/pip install -q tensorboard==2.21.0
	$(BIN)/tensorboard --logdir runs

# the suite in TEST_WORKERS processes (pytest-xdist), each test file in one of them so that its module
# fixtures (a trained smoke run, say) are built once; TEST_WORKERS=0: in this process
TEST_WORKERS ?= 2
test: setup
	JAX_PLATFORMS=cpu $(BIN)/python -m pytest $(if $(filter-out 0,$(TEST_WORKERS)),-n $(TEST_WORKERS) --dist loadfile)

assets: setup
	$(BIN)/python -m swaqjax.robots.build --all

bench: setup
	$(BIN)/python -m swaqjax.bench all --robot $(ROBOT)

lint: setup
	$(BIN)/pip install -q ruff==0.14.0
	$(BIN)/ruff check swaqjax tests

clean:
	rm -rf $(VENV) runs
