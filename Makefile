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
RUN ?=

TRAIN_ARGS := --robot $(ROBOT) --method $(METHOD) --preset $(PRESET) --seed $(SEED) \
	$(if $(ENVS),--num-envs $(ENVS)) $(if $(ITERS),--iterations $(ITERS)) $(if $(RUN),--run $(RUN))

.PHONY: setup train eval test assets bench lint clean

$(BIN)/.installed: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e ".[test]"
	touch $@

setup: $(BIN)/.installed

train: setup
	$(BIN)/python -m swaqjax.train $(TRAIN_ARGS)

eval: setup
	$(BIN)/python -m swaqjax.eval --run runs/$(RUN)

test: setup
	JAX_PLATFORMS=cpu $(BIN)/python -m pytest

assets: setup
	$(BIN)/python -m swaqjax.robots.build --all

bench: setup
	$(BIN)/python -m swaqjax.bench all --robot $(ROBOT)

lint: setup
	$(BIN)/pip install -q ruff==0.14.0
	$(BIN)/ruff check swaqjax tests

clean:
	rm -rf $(VENV) runs
