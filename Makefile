# Two commands on a fresh machine: `make demo` and `make test`. Everything else is optional.
SHELL := /bin/bash
PY_BOOT ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: venv demo test test-e2e lint typecheck openapi openapi-check up down status bench data train train-clara eval-clara eval-vine eval-persona motion-data train-motion eval-motionlm clean

$(STAMP): requirements.txt requirements-nodeps.txt pyproject.toml
	test -x $(PY) || $(PY_BOOT) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps -r requirements-nodeps.txt
	$(PY) -m pip install --quiet --no-deps -e .
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(PY) -m tools.launcher demo

up: $(STAMP)
	$(PY) -m tools.launcher up

down: $(STAMP)
	$(PY) -m tools.launcher down

status: $(STAMP)
	$(PY) -m tools.launcher status

openapi: $(STAMP)
	$(PY) -m tools.openapi_export

openapi-check: $(STAMP)
	$(PY) -m tools.openapi_export --check

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

typecheck: $(STAMP)
	$(VENV)/bin/mypy

test: lint typecheck openapi-check
	$(PY) -m pytest

# The operator console in headless Chromium against the whole platform (also part of `make
# test`; skipped, saying why, where /usr/bin/chromium is missing: apt-get install chromium).
test-e2e: $(STAMP)
	$(PY) -m pytest -m e2e tests/e2e

bench: $(STAMP)
	$(PY) bench/gateway.py
	$(PY) bench/llm.py
	$(PY) bench/llm_scoring.py
	$(PY) bench/sim.py
	$(PY) bench/clara.py
	$(PY) bench/persona.py
	$(PY) bench/motion.py
	$(PY) bench/vine_training.py
	$(PY) bench/vine.py --checkpoints $(or $(wildcard .cache/checkpoints/planner),models/vine/planner)

# Mixed-quality demonstrations for VINE (450 plug insertion, 240 drawer packing episodes),
# then System 1's noise-injected extra demonstrations (400 / 200, under <task>/noisy/);
# resumable; written to .cache/datasets/ (HRI_DATA_DIR).
data: $(STAMP)
	$(PY) -m pipelines.vine_data.generate --task all
	$(PY) -m pipelines.vine_data.generate --task all --noisy

# VINE for every task: System 2 (chain, tree, full) and System 1 (subgoal, flat), the
# datasets first if missing; finished checkpoints are kept (docs/planner.md, docs/controller.md).
# Plug insertion's System 1 is trained twice: a first round on the demonstrations, whose
# rollouts on training plans the scripted operator takes over (pipelines/takeovers/),
# then System 1, the flat policy and its blind ablation on the demonstrations plus those
# takeovers (the same data for all three). Drawer packing's is trained once, without takeovers: with them its held-out
# demonstration plans fell from 7/20 to 3/20 and 4/20 (docs/controller.md).
# Six job chains, longest first, two at a time on one core each (a chain starts when a core
# frees up). TRAIN_PRECISION (auto, float32, bfloat16) is the flow-matching policies'
# precision: auto is bfloat16 autocast where the CPU has bf16 units (AVX512-BF16 / AMX) and
# float32 elsewhere, where emulated bf16 makes a step many times slower (bench/vine_training.py).
DATA_DIR ?= .cache/datasets
CHECKPOINT_DIR ?= $(or $(HRI_CHECKPOINT_DIR),.cache/checkpoints)
ROUND0 := $(CHECKPOINT_DIR)/controller-round0
TRAIN_PRECISION ?= auto
PLANNER_TRAIN := $(PY) -m services.planner.train --threads 1
POLICY_TRAIN := $(PY) -m services.controller.train --threads 1 --precision $(TRAIN_PRECISION)
TAKEOVERS := $(PY) -m pipelines.takeovers
SYSTEM1_WITH_TAKEOVERS = $(POLICY_TRAIN) --task $(1) --policy subgoal --no-takeover --out $(ROUND0) \
	&& $(TAKEOVERS) --task $(1) --checkpoint $(ROUND0)/$(1)-subgoal \
	&& $(POLICY_TRAIN) --task $(1) --policy subgoal && $(POLICY_TRAIN) --task $(1) --policy flat \
	&& $(POLICY_TRAIN) --task $(1) --policy flat_blind
SYSTEM1 = $(POLICY_TRAIN) --task $(1) --policy subgoal --no-takeover \
	&& $(POLICY_TRAIN) --task $(1) --policy flat --no-takeover \
	&& $(POLICY_TRAIN) --task $(1) --policy flat_blind --no-takeover
train: $(STAMP)
	@test -s $(DATA_DIR)/plug_insertion/sys2.jsonl -a -s $(DATA_DIR)/drawer_packing/sys2.jsonl \
		|| $(PY) -m pipelines.vine_data.generate --task all
	@test -s $(DATA_DIR)/plug_insertion/noisy/report.md -a -s $(DATA_DIR)/drawer_packing/noisy/report.md \
		|| $(PY) -m pipelines.vine_data.generate --task all --noisy
	@printf '%s\n' \
		"$(call SYSTEM1_WITH_TAKEOVERS,plug_insertion)" \
		"$(PLANNER_TRAIN) --task plug_insertion --variant full" \
		"$(call SYSTEM1,drawer_packing)" \
		"$(PLANNER_TRAIN) --task plug_insertion --variant chain && $(PLANNER_TRAIN) --task plug_insertion --variant tree" \
		"$(PLANNER_TRAIN) --task drawer_packing --variant full" \
		"$(PLANNER_TRAIN) --task drawer_packing --variant chain && $(PLANNER_TRAIN) --task drawer_packing --variant tree" \
		| xargs -d '\n' -P 2 -I{} bash -c '{}'

# Closed-loop success (Table 3.1) and the K curve (Fig. 3.8): EPISODES per task, split and
# method (default 45); writes results/vine_eval.json and results/vine-eval/report.md.
EPISODES ?= 45
eval-vine: $(STAMP)
	$(PY) -m pipelines.vine_eval --episodes $(EPISODES)

# CLARA and every baseline on the labelled test set (docs/clara.md); about 45 min on 2 cores.
# MASK without people: the 10 built-in personas infused on the embedded LLM (about 5 min
# each on 2 cores, resumable), then identified from behaviour; writes results/persona_eval.json.
eval-persona: $(STAMP)
	$(PY) -m pipelines.persona_eval --seeds $(or $(SEEDS),20)

# CLARA's adapted planner (docs/clara.md): LoRA on the embedded SmolLM2-135M over the
# project's generated planning corpus, 45 min of wall clock by default on 2 cores (resumable:
# run it again to go on), written to .cache/checkpoints/clara-planner/model.
train-clara: $(STAMP)
	$(PY) -m pipelines.clara_planner.train $(if $(BUDGET),--budget-minutes $(BUDGET))

eval-clara: $(STAMP)
	$(PY) -m pipelines.clara_eval --out results/clara-eval --calibration-stride 3 --test-stride 1

# MoLaM (chapter 5). The synthetic two-person interaction corpus (docs/motion-corpus.md):
# 4000 / 400 / 800 clips, about 3 min on one core, written to $(DATA_DIR)/motion/synthetic.
MOTION_DATA := $(DATA_DIR)/motion/synthetic
motion-data: $(STAMP)
	$(PY) -m pipelines.motion_corpus --out $(MOTION_DATA)

# Every MoLaM model on the corpus' train split, within a CPU budget of about 2 h on 2 cores:
# two chains of one thread each. Chain 1: the RQ-VAE tokenizer (stage 1, 20 min), alignment
# (stage 2, 25 min) and instruction tuning (stage 3, 25 min) into $(CHECKPOINT_DIR)/motionlm,
# the bundle the service serves, then the evaluation's retrieval model (12 min). Chain 2: the
# depth-1 VQ tokenizer (20 min), the two-stage baseline (25 + 25 min) and the VQ ablation's
# stages 2-3 for the steps the shipped MoLaM bundle took in its 25 + 25 min (232 + 250,
# models/motionlm/bundle.json), so a loaded machine does not shorten the ablation alone. Each step resumes where
# it stopped; the budget is each step's --budget-minutes (docs/motion-language-model.md says
# what it buys).
MOTION_TOKENIZER := $(PY) -m services.motionlm.train.tokenizer --data $(MOTION_DATA) --threads 1 --budget-minutes 20
MOTION_LM := $(PY) -m services.motionlm.train.language --data $(MOTION_DATA) --threads 1 --max-len 512 --lr 5e-4
MOTION_CHAIN_MOLAM = $(MOTION_TOKENIZER) --out $(CHECKPOINT_DIR)/motion-tokenizer \
	&& $(MOTION_LM) --stage align --tokenizer $(CHECKPOINT_DIR)/motion-tokenizer --init packaged \
		--out $(CHECKPOINT_DIR)/motionlm-align --budget-minutes 25 \
	&& $(MOTION_LM) --stage instruct --tokenizer $(CHECKPOINT_DIR)/motion-tokenizer \
		--init $(CHECKPOINT_DIR)/motionlm-align --out $(CHECKPOINT_DIR)/motionlm --budget-minutes 25 \
	&& $(PY) -m pipelines.motionlm_eval.train_retrieval --corpus $(MOTION_DATA) \
		--out $(CHECKPOINT_DIR)/motion-retrieval --minutes 12 --threads 1 --resume
MOTION_CHAIN_BASELINES = $(MOTION_TOKENIZER) --depth 1 --out $(CHECKPOINT_DIR)/motion-tokenizer-vq1 \
	&& $(PY) -m pipelines.motionlm_eval.two_stage.train --corpus $(MOTION_DATA) \
		--tokenizer $(CHECKPOINT_DIR)/motion-tokenizer --out $(CHECKPOINT_DIR)/motion-two-stage \
		--threads 1 --minutes-captioner 25 --minutes-generator 25 --resume \
	&& $(MOTION_LM) --stage align --tokenizer $(CHECKPOINT_DIR)/motion-tokenizer-vq1 --init packaged \
		--out $(CHECKPOINT_DIR)/motionlm-vq1-align --steps 232 --budget-minutes 60 \
	&& $(MOTION_LM) --stage instruct --tokenizer $(CHECKPOINT_DIR)/motion-tokenizer-vq1 \
		--init $(CHECKPOINT_DIR)/motionlm-vq1-align --out $(CHECKPOINT_DIR)/motionlm-vq1 \
		--steps 250 --budget-minutes 60
train-motion: $(STAMP)
	@test -s $(MOTION_DATA)/manifest.json || $(PY) -m pipelines.motion_corpus --out $(MOTION_DATA)
	@printf '%s\n' "$(MOTION_CHAIN_MOLAM)" "$(MOTION_CHAIN_BASELINES)" | xargs -d '\n' -P 2 -I{} bash -c '{}'

# D.12 on the corpus' held-out test split: MoLaM, the two-stage baseline and the VQ ablation
# on the same MOTION_ITEMS test items per task; writes results/motionlm_eval.json and
# results/motionlm-eval/tables.md.
MOTION_ITEMS ?= 32
eval-motionlm: $(STAMP)
	$(PY) -m pipelines.motionlm_eval --corpus $(MOTION_DATA) --limit $(MOTION_ITEMS) \
		--molam $(CHECKPOINT_DIR)/motionlm --vq-depth1 $(CHECKPOINT_DIR)/motionlm-vq1 \
		--tokenizer $(CHECKPOINT_DIR)/motion-tokenizer --two-stage $(CHECKPOINT_DIR)/motion-two-stage \
		--retrieval $(CHECKPOINT_DIR)/motion-retrieval --out results/motionlm-eval

clean:
	rm -rf .run .pytest_cache .mypy_cache .ruff_cache
