# mango-jax: one target per stage. Every target installs what it needs into .venv first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OBJECT ?= contactdb+cylinder_small

.PHONY: help install test demo assets hands objects gaussians sim pretrain train eval data baseline bench results clean

help:
	@echo "make demo | test | assets | hands | objects | gaussians | sim | pretrain | train | eval | data | bench"

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q

demo: $(STAMP)
	$(BIN)/python -m mango_jax demo --object $(DEMO_OBJECT)

assets: $(STAMP)
	$(BIN)/python -m mango_jax assets download --dest assets

hands: $(STAMP)
	$(BIN)/python -m mango_jax hands all

objects: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m mango_jax objects decompose --all --out mango_jax/data/convex

# Full-resolution defaults are for a GPU; GAUSSIANS_CONFIG=cpu is the small setting the committed
# primitives were made with.
GAUSSIANS_CONFIG ?= gpu
gaussians: $(STAMP)
	$(BIN)/python -m mango_jax gaussians fit --all --config $(GAUSSIANS_CONFIG)
	$(BIN)/python -m mango_jax gaussians quality --json experiments/results/gaussians_quality.json --markdown experiments/results/gaussians_tables.md

# Simulation test on mixed-quality grasps per hand: success and throughput, C (and MJX where a GPU is).
sim: $(STAMP)
	$(BIN)/python experiments/bench_sim.py --hands shadowhand,allegro,barrett --object contactdb+cube_medium --batches 1024 --c-batch 64 --out runs/bench_sim.json

# Both encoders (with and without L_kin), evaluated side by side, exported as release files.
PRETRAIN_ARGS ?=
pretrain: $(STAMP)
	$(BIN)/python -m mango_jax pretrain train --workdir runs/pretrain $(PRETRAIN_ARGS)
	$(BIN)/python -m mango_jax pretrain train --workdir runs/pretrain_nokin --config.no_kin=true $(PRETRAIN_ARGS)
	$(BIN)/python -m mango_jax pretrain evaluate --workdir runs/pretrain --workdir runs/pretrain_nokin
	$(BIN)/python -m mango_jax pretrain export --workdir runs/pretrain --out mango_jax/data/robot_encoder.msgpack
	$(BIN)/python -m mango_jax pretrain export --workdir runs/pretrain_nokin --out mango_jax/data/robot_encoder_nokin.msgpack

# The interaction-field model on the committed grasp set (paper defaults), exported as the release.
TRAIN_ARGS ?=
train: $(STAMP)
	$(BIN)/python -m mango_jax train --workdir runs/field $(TRAIN_ARGS)
	$(BIN)/python -m mango_jax train export --workdir runs/field --out mango_jax/data/field_model.msgpack

# Table I: the released field model on both test splits, judged by the simulation test (resumable).
EVAL_ARGS ?=
eval: $(STAMP)
	$(BIN)/python -m mango_jax eval run --out runs/eval $(EVAL_ARGS) --markdown runs/eval/table1.md

data: $(STAMP)
	$(BIN)/python -m mango_jax data data
	$(BIN)/python -m mango_jax data priors

baseline: $(STAMP)
	$(BIN)/python -m mango_jax data baseline
	$(BIN)/python -m mango_jax data report

# Benchmarks (not tests): results are written under runs/ and copied into experiments/RESULTS.md by hand.
bench: $(STAMP)
	$(BIN)/python experiments/bench_fk.py
	$(BIN)/python experiments/bench_sim.py --object contactdb+cube_medium --batches 1024,4096 --out runs/bench_sim.json
	$(BIN)/python experiments/bench_gaussians.py --n 4 --batch 0 --json runs/bench_gaussians.json
	$(BIN)/python experiments/bench_synth.py --out runs/bench_synth.json

# Regenerate experiments/RESULTS.md's record blocks from the committed JSON records.
results: $(STAMP)
	$(BIN)/python -m mango_jax.eval.records --results experiments/RESULTS.md --records experiments/results/records

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache
