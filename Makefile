# mango-jax: one target per stage. Every target installs what it needs into .venv first.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DEMO_OBJECT ?= contactdb+camera

.PHONY: help install test demo assets hands objects gaussians sim pretrain train eval ablations ablation-gaussians data robust baseline bench results clean

help:
	@echo "make demo | test | assets | hands | objects | gaussians | sim | pretrain | train | eval | ablations | data | robust | bench"

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

# The suite is compile-bound (XLA on one core per process) and its processes often wait (CLI
# subprocesses, the two-process run, serial stretches of compilation): three workers on CI's two
# cores finish sooner than two (RESULTS.md, "`make test` wall time"); a test file's tests stay on
# one worker so its module fixtures are built once.
TEST_WORKERS ?= 3
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder --durations=25

demo: $(STAMP)
	$(BIN)/python -m mango_jax demo --object $(DEMO_OBJECT) --out runs

assets: $(STAMP)
	$(BIN)/python -m mango_jax assets download --out assets

hands: $(STAMP)
	$(BIN)/python -m mango_jax hands all --out hands_mjcf

objects: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m mango_jax objects decompose --all --out mango_jax/data/convex

# Full-resolution defaults are for a GPU; GAUSSIANS_PRESET=cpu is the small setting the committed
# primitives were made with.
GAUSSIANS_PRESET ?= gpu
gaussians: $(STAMP)
	$(BIN)/python -m mango_jax gaussians fit --all --preset $(GAUSSIANS_PRESET) --out mango_jax/data/gaussians
	$(BIN)/python -m mango_jax gaussians quality --fits mango_jax/data/gaussians --json experiments/results/gaussians_quality.json --markdown experiments/results/gaussians_tables.md

# Simulation test on mixed-quality grasps per hand: success and throughput, C (and MJX where a GPU is).
sim: $(STAMP)
	$(BIN)/python -m experiments.bench_sim --hands shadowhand,allegro,barrett --object contactdb+cube_medium --batches 1024 --c-batch 64 --out runs/bench_sim.json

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

# The committed destinations of the data stage: the grasp set (package data), the resume state
# and the baseline cache (experiments/results), the contact priors (beside the converted hands).
GRASPS := mango_jax/data/grasps
CANDIDATES := experiments/results/graspdata_candidates
BASELINE := experiments/results/graspdata_baseline
REPORT := --grasps $(GRASPS) --cache $(BASELINE) --report experiments/results/graspdata.md

# Table I: the released field model on both test splits, judged by the simulation test (resumable).
EVAL_ARGS ?=
eval: $(STAMP)
	$(BIN)/python -m mango_jax eval run --out runs/eval $(EVAL_ARGS) --baseline $(BASELINE) --markdown runs/eval/table1.md --figure runs/eval/table1.png

# Table II: every ablation variant (python -m mango_jax ablations list) trained with the Table I
# release's schedule and judged with its protocol; runs what is missing (resumable; on a GPU see
# experiments/device/ablations.sh), then regenerates the table, its record and the curves.
# A folder of finished results (no releases, no checkpoints) regenerates without any work:
# make ablations ABLATIONS_OUT=experiments/results/ablations
ABLATIONS_OUT ?= runs/ablations
ABLATION_ARGS ?=
ablations: $(STAMP)
	$(BIN)/python -m mango_jax ablations run --out $(ABLATIONS_OUT) --no-progress $(ABLATION_ARGS)
	$(BIN)/python -m mango_jax ablations table --out $(ABLATIONS_OUT) --markdown $(ABLATIONS_OUT)/table2.md \
	  --record experiments/results/records/table2.json --figure experiments/results/ablations_curves.png
	$(BIN)/python -m mango_jax results --results experiments/RESULTS.md --records experiments/results/records

# Primitives at G = 64 / 128 / 512 for the G variants (committed; about 21 min on a 2-core CPU,
# one GPU call: experiments/device/ablation_gaussians.sh); the committed preset, so only G differs.
ablation-gaussians: $(STAMP)
	$(BIN)/python -m mango_jax gaussians budgets --all --budgets 64,128,512 --preset cpu --out mango_jax/data/gaussians

# Training set v2: pairs are done at 80 robust grasps within 10 mm (DataConfig.keep=robust);
# round labels in $(CANDIDATES)_robust. Synthesis of new rounds wants a GPU.
data: $(STAMP)
	$(BIN)/python -m mango_jax data data --grasps $(GRASPS) --candidates $(CANDIDATES) --config.keep=robust
	$(BIN)/python -m mango_jax data report $(REPORT)
	$(BIN)/python -m mango_jax data priors --grasps $(GRASPS) --priors hands_mjcf --figures experiments/results

# Training set v2: every stored grasp judged under the nominal test and the six robust variants
# (MuJoCo C on all cores, per pair, resumable; hours on 2 cores), then the labels merged into the
# grasp set (the field model's data.grasps=robust keeps the robust ones).
ROBUST := experiments/results/robust_trainset_all
robust: $(STAMP)
	$(BIN)/python -m mango_jax data robust-judge --grasps $(GRASPS) --judged $(ROBUST)
	$(BIN)/python -m mango_jax data robust --judged $(ROBUST) --grasps $(GRASPS) --json $(ROBUST).json

baseline: $(STAMP)
	$(BIN)/python -m mango_jax data baseline --candidates $(CANDIDATES)/baseline --cache $(BASELINE)
	$(BIN)/python -m mango_jax data report $(REPORT)

# Benchmarks (not tests): each writes its results under runs/; the committed records are in
# experiments/results/records (see `make results`).
bench: $(STAMP)
	$(BIN)/python -m experiments.bench_fk
	$(BIN)/python -m experiments.bench_sim --object contactdb+cube_medium --batches 1024,4096 --out runs/bench_sim.json
	$(BIN)/python -m experiments.bench_gaussians --n 4 --batch 0 --json runs/bench_gaussians.json
	$(BIN)/python -m experiments.bench_synth --out runs/bench_synth.json
	$(BIN)/python -m experiments.bench_field_fused

# Regenerate experiments/RESULTS.md's record blocks from the committed JSON records.
results: $(STAMP)
	$(BIN)/python -m mango_jax results --results experiments/RESULTS.md --records experiments/results/records

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache
