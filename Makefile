# objdis: `make help` lists the targets.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
export MUJOCO_GL ?= egl

.PHONY: help setup test test-slow lint quickstart datasets expert-test bench learning-signal agents-cpu seg-lite0 \
	seg-lite0-scratch seg-lite0-sim seg-lite0-depth seg-lite0-19k seg-curves \
	reproduce-tiny reproduce-cpu reproduce-all clean

help: ## list the targets
	@grep -E '^[a-zA-Z_-]+:.*?## ' $(MAKEFILE_LIST) | awk 'BEGIN {FS = ":.*?## "}; {printf "  \033[36m%-12s\033[0m %s\n", $$1, $$2}'

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q "torch==2.13.0"
	$(PIP) install -q -e ".[dev]"
	touch $@

setup: $(VENV)/.installed ## create .venv and install objdis with its dependencies (torch 2.13.0 CPU)

# pytest-xdist workers of make test (0: one process); a test file's tests, and the tiny agents' tests, stay on one worker
PYTEST_WORKERS ?= 2
test: setup ## run the test suite (fast layers, on PYTEST_WORKERS=2 pytest-xdist workers; slow checks: make test-slow)
	$(PY) -m pytest -q -p no:cacheprovider -n $(PYTEST_WORKERS) --dist loadgroup; rc=$$?; if [ $$rc -eq 5 ]; then echo "pytest collected no tests: failing"; exit 1; fi; exit $$rc

test-slow: setup ## run the slow-marked checks too
	$(PY) -m pytest -q -m "slow or not slow"

lint: setup ## ruff lint
	$(VENV)/bin/ruff check src tests

quickstart: setup ## the pipeline end to end on the tiny profile: datasets, the segmenter, an expert episode (video + picture), eval, a policy trained and evaluated, bench
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=tasks
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=queries
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=seg
	$(VENV)/bin/objdis train-seg profile=tiny resume=true
	$(VENV)/bin/objdis eval-seg profile=tiny
	$(VENV)/bin/objdis demo profile=tiny scene=12
	$(VENV)/bin/objdis eval profile=tiny policy=expert split=test
	$(VENV)/bin/objdis train-policy profile=tiny model=mvole trainer=dagger resume=true
	$(VENV)/bin/objdis eval profile=tiny checkpoint=outputs/train-policy/tiny/mvole-gt-dagger/policy.pt split=test
	$(VENV)/bin/objdis bench env profile=tiny

datasets: setup ## the full task dataset (30 kitchens, ~1,100 val and test tasks), the query images, the segmentation frames (profile=cpu: 8,000 train)
	$(VENV)/bin/objdis gen-dataset dataset=tasks
	$(VENV)/bin/objdis gen-dataset dataset=queries
	$(VENV)/bin/objdis gen-dataset dataset=seg profile=cpu

expert-test: datasets ## the privileged expert on the 1,110 test tasks (the solvability check)
	$(VENV)/bin/objdis eval policy=expert split=test

TINY_SIGNAL := profile=tiny model=mvole model.hidden=512 model.embed=512 train_policy.num_envs=8 train_policy.workers=2 \
	train_policy.ppo.rollout=128 train_policy.frames=60000 train_policy.max_minutes=15 train_policy.snapshot_frames=10000
learning-signal: setup ## ~1 h: m-VOLE (GT masks) on the tiny kitchens, staged imitation (15 min) and PPO (60k frames), their snapshots on 100 tiny test tasks
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=tasks
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=queries
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=seg
	$(VENV)/bin/objdis train-seg profile=tiny resume=true
	$(VENV)/bin/objdis train-policy $(TINY_SIGNAL) trainer=dagger perception.locator.signed=true resume=true \
		train_policy.imitation.forcing_frames=25000 train_policy.imitation.anneal_frames=20000 \
		train_policy.imitation.replay=48 train_policy.imitation.replay_sample=8 train_policy.imitation.minibatches=2 \
		train_policy.out=outputs/train-policy/tiny-signal/mvole-gt-signed-dagger
	$(VENV)/bin/objdis train-policy $(TINY_SIGNAL) trainer=ppo resume=true train_policy.out=outputs/train-policy/tiny-signal/mvole-gt-ppo
	$(VENV)/bin/objdis curves profile=tiny eval.workers=2 curves.episodes=100 \
		'curves.runs=[outputs/train-policy/tiny-signal/mvole-gt-signed-dagger,outputs/train-policy/tiny-signal/mvole-gt-ppo]' \
		'curves.labels=[dagger-signed,ppo]' 'curves.title=tiny m-VOLE GT'

EXPERIMENTS = table_main table_episode_lengths table_depth_noise table_zero_shot table_reward_ablation table_qualitative \
	table_segmentation
SWEEPS = mask_dropout partial_masks confusion motion_noise trajectory_divergence
TINY_OUT = outputs/tiny
TINY_AGENTS = agents=tiny out_dir=$(TINY_OUT) env.max_steps=50  # short episodes: a smoke test of every step

agents-cpu: datasets ## hours, resumable: the main table's agents on profile=cpu trained, shipped to docs/results/cpu, evaluated
	test -f $(LITE0_FILE) || $(VENV)/bin/objdis train-seg profile=cpu resume=true $(LITE0_SEG)
	test -f $(LITE0_FILE) || $(VENV)/bin/objdis eval-seg profile=cpu segmenter.checkpoint=$(LITE0_MODEL)
	test -f $(LITE0_FILE) || $(VENV)/bin/objdis diagnose mask-operating-point \
		segmenter=$(LITE0_MODEL) episodes=24 split=val record=true
	$(VENV)/bin/objdis agents run agents=cpu

# the segmentation table's category segmenter (the detector stand-in) is trained with this recipe (15 epochs, 134
# min on 2 cores), as the predicted-mask rows' segmenter was until 2026-12-24 (segmenter-masks-15ep.pt, in git
# history: this recipe and train_seg.query_class_weight=1.0; docs/benchmarks.md). Each one's mask threshold:
# eval-seg's choice by val IoU, then the one with the most detections per false alarm on 24 val tasks, where the
# estimator's aggregate needs them (mask_operating_point record=true; 0.99 for the first)
SEG_TRIAL = train_seg.queries_per_scene=2 train_seg.query_fusion=gated train_seg.dice_weight=1.0 train_seg.epochs=15
CATEGORY_MODEL = outputs/train-seg/cpu-category/model.pt
# the ImageNet-pretrained segmenter (beyond the paper): that recipe on EfficientNet-Lite0 trunks for 30 epochs (the
# efficientnet-lite0 wheel's weights), a presence output and hard negatives (objdis.perception.backbone)
LITE0_RECIPE = train_seg.queries_per_scene=2 train_seg.query_fusion=gated train_seg.dice_weight=1.0 \
	train_seg.backbone=lite0 train_seg.presence_weight=1.0 train_seg.hard_negative_share=0.5 \
	train_seg.negative_share=0.3 train_seg.epochs=30 train_seg.lr_drop_epoch=15
LITE0_SEG = $(LITE0_RECIPE) train_seg.imagenet_weights=package train_seg.freeze_query_trunk=true \
	train_seg.frozen_bn=true train_seg.trunk_lr_scale=0.1 train_seg.out=outputs/train-seg/cpu-lite0
# the epoch of the best val mean IoU (model.pt: the last epoch's)
LITE0_MODEL = outputs/train-seg/cpu-lite0/best.pt
# the predicted-mask rows' segmenter (agents.mask_segmenter in conf/agents/cpu.yaml), shipped from LITE0_MODEL
LITE0_FILE = docs/results/cpu/segmenter-lite0.pt
comma := ,
LITE0_SCRATCH = $(LITE0_RECIPE) train_seg.out=outputs/train-seg/cpu-lite0-scratch
LITE0_SIM = $(LITE0_RECIPE) train_seg.imagenet_weights=package train_seg.freeze_query_trunk=true \
	train_seg.frozen_bn=true train_seg.trunk_lr_scale=0.1 train_seg.query_similarity=true \
	train_seg.out=outputs/train-seg/cpu-lite0-sim
# the segmentation frames again with their depth (the same frames: rendering depth draws nothing random)
SEG_DEPTH_DATA = data/seg-depth
# beyond the paper, issue "Perception the estimator can trust": the shipped Lite0 segmenter's epoch (LITE0_MODEL)
# fine-tuned with the frame's depth as a fourth scene channel, at the learning rate its best epoch came at (3e-5,
# after the drop); its control is LITE0_SEG's own epochs 22-30 at that rate without depth (val IoU 0.465-0.487)
# Measured 2026-12-24: val IoU 0.490, 0.479, 0.475 at epochs 1-3 (train_seg.depth_lr_scale=10: 0.486, 0.483): no gain
# it starts from LITE0_MODEL where that run is on this machine, else from the shipped fp16 file of the same epoch
LITE0_START = $(if $(wildcard $(LITE0_MODEL)),$(LITE0_MODEL),$(LITE0_FILE))
LITE0_DEPTH = $(LITE0_RECIPE) train_seg.imagenet_weights=package train_seg.freeze_query_trunk=true \
	train_seg.frozen_bn=true train_seg.trunk_lr_scale=0.1 train_seg.depth_input=true \
	train_seg.data_dir=$(SEG_DEPTH_DATA) train_seg.init_from=$(LITE0_START) train_seg.lr=3.0e-5 \
	train_seg.lr_drop_epoch=0 train_seg.epochs=8 train_seg.out=outputs/train-seg/cpu-lite0-depth

# beyond the cpu profile, issue "Perception the estimator can trust": the paper's data scale for the same segmenter:
# 240 frames a train kitchen (19,200, the dataset's default; profile=cpu: 100, 8,000), the val and test frames the cpu
# profile's 40 a kitchen (the same 800 + 800 frames, so the curves compare), the shipped epoch fine-tuned at 3e-5 (its
# control again LITE0_SEG's epochs 22-30 at that rate on the 8,000: val IoU 0.465-0.487)
SEG_FULL_DATA = data/seg-19k
LITE0_FULL = $(LITE0_RECIPE) train_seg.imagenet_weights=package train_seg.freeze_query_trunk=true \
	train_seg.frozen_bn=true train_seg.trunk_lr_scale=0.1 train_seg.data_dir=$(SEG_FULL_DATA) \
	train_seg.init_from=$(LITE0_START) train_seg.lr=3.0e-5 train_seg.lr_drop_epoch=0 train_seg.epochs=8 \
	train_seg.out=outputs/train-seg/cpu-lite0-19k

seg-lite0: datasets ## hours, resumable: the ImageNet-pretrained Lite0 segmenter on profile=cpu, then its eval-seg
	$(VENV)/bin/objdis train-seg profile=cpu resume=true $(LITE0_SEG)
	$(VENV)/bin/objdis eval-seg profile=cpu segmenter.checkpoint=$(LITE0_MODEL)

seg-lite0-scratch: datasets ## hours, resumable: the same recipe from random trunks (pretrained against scratch)
	$(VENV)/bin/objdis train-seg profile=cpu resume=true $(LITE0_SCRATCH)

seg-lite0-sim: datasets ## hours, resumable: the Lite0 recipe with the query-scene similarity maps (query_similarity)
	$(VENV)/bin/objdis train-seg profile=cpu resume=true $(LITE0_SIM)

seg-lite0-depth: datasets ## hours, resumable: the Lite0 segmenter fine-tuned with depth as a 4th scene channel
	$(VENV)/bin/objdis gen-dataset dataset=seg profile=cpu dataset.depth=true dataset.out=$(SEG_DEPTH_DATA)
	$(VENV)/bin/objdis train-seg profile=cpu resume=true $(LITE0_DEPTH)

seg-lite0-19k: datasets ## hours, resumable: the Lite0 segmenter fine-tuned on the paper's 19,200 training frames
	$(VENV)/bin/objdis gen-dataset dataset=seg profile=cpu 'dataset.frames_per_kitchen=[240,40,40]' \
		dataset.out=$(SEG_FULL_DATA)
	$(VENV)/bin/objdis train-seg profile=cpu resume=true $(LITE0_FULL)

seg-curves: setup ## seconds: both Lite0 runs' validation by epoch, into docs/results/cpu/segmenter-lite0/
	$(VENV)/bin/objdis diagnose seg-curves out=docs/results/cpu/segmenter-lite0 \
		'title=Lite0 segmenter, cpu recipe: ImageNet-pretrained (query network frozen) against random trunks' \
		runs=pretrained:outputs/train-seg/cpu-lite0,scratch:outputs/train-seg/cpu-lite0-scratch$(if $(wildcard \
		outputs/train-seg/cpu-lite0-sim/metrics.csv),$(comma)similarity:outputs/train-seg/cpu-lite0-sim)

reproduce-tiny: setup ## minutes: every experiment and sweep on the tiny agents, and the report (outputs/tiny/report/report.md)
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=tasks
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=queries
	$(VENV)/bin/objdis gen-dataset profile=tiny dataset=seg
	$(VENV)/bin/objdis train-seg profile=tiny resume=true out_dir=$(TINY_OUT)
	$(VENV)/bin/objdis train-seg profile=tiny resume=true out_dir=$(TINY_OUT) train_seg.condition=category 'train_seg.out=$${out_dir}/train-seg/tiny-category'
	$(VENV)/bin/objdis agents run $(TINY_AGENTS) train_policy.progress=false
	for e in $(EXPERIMENTS); do $(VENV)/bin/objdis experiment $$e $(TINY_AGENTS) launcher=joblib hydra.launcher.n_jobs=2 || exit 1; done
	for s in $(SWEEPS); do $(VENV)/bin/objdis ablate sweep=$$s $(TINY_AGENTS) launcher=joblib hydra.launcher.n_jobs=2 || exit 1; done
	$(VENV)/bin/objdis report out_dir=$(TINY_OUT) 'report.title="objdis results (profile=tiny: a smoke test, not results)"'

reproduce-cpu: agents-cpu ## a day on 2 cores, resumable (a rerun skips what is done): every experiment and sweep on the cpu agents, the report in docs/results/cpu/report/
	$(VENV)/bin/objdis train-seg profile=cpu resume=true $(SEG_TRIAL) train_seg.condition=category \
		'train_seg.out=$${out_dir}/train-seg/cpu-category'
	test -f outputs/eval-seg/cpu-category.done || ($(VENV)/bin/objdis eval-seg profile=cpu segmenter_model=category \
		&& $(VENV)/bin/objdis diagnose mask-operating-point segmenter=$(CATEGORY_MODEL) episodes=24 \
			split=val record=true && touch outputs/eval-seg/cpu-category.done)
	for e in $(EXPERIMENTS); do $(VENV)/bin/objdis experiment $$e agents=cpu || exit 1; done
	for s in $(SWEEPS); do $(VENV)/bin/objdis ablate sweep=$$s agents=cpu || exit 1; done
	$(VENV)/bin/objdis report report.dir=docs/results/cpu/report report.readings=docs/results/cpu/readings.md 'report.title="objdis results (profile=cpu, 2 cores)"'

reproduce-all: datasets ## a GPU cluster (see README): the paper's scale, DD-PPO 20M frames per row, SLURM launcher for the sweeps
	$(VENV)/bin/objdis gen-dataset dataset=seg paths.seg=$(PAPER_SEG)
	$(VENV)/bin/objdis train-seg profile=paper resume=true train_seg.device=cuda out_dir=outputs/paper paths.seg=$(PAPER_SEG)
	$(VENV)/bin/objdis train-seg profile=paper resume=true train_seg.device=cuda out_dir=outputs/paper paths.seg=$(PAPER_SEG) train_seg.condition=category 'train_seg.out=$${out_dir}/train-seg/paper-category'
	$(VENV)/bin/objdis agents run agents=paper out_dir=outputs/paper
	for e in $(EXPERIMENTS); do $(VENV)/bin/objdis experiment $$e agents=paper out_dir=outputs/paper launcher=$(LAUNCHER) || exit 1; done
	for s in $(SWEEPS); do $(VENV)/bin/objdis ablate sweep=$$s agents=paper out_dir=outputs/paper launcher=$(LAUNCHER) || exit 1; done
	$(VENV)/bin/objdis report out_dir=outputs/paper 'report.title="objdis results (profile=paper)"'

LAUNCHER ?= submitit_slurm
PAPER_SEG = data/seg-paper  # the paper-scale segmentation frames (19,200 train), beside the cpu profile's data/seg

bench: setup ## env speed benchmark at 224x224 and 128x128
	$(VENV)/bin/objdis bench env

clean: ## remove every command's run folders under outputs/ (demo, eval-*, bench-env, ...) and MuJoCo's log; keeps data/ and .venv
	rm -rf $(wildcard outputs/*/) MUJOCO_LOG.TXT
