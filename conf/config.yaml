# objdis root config. Every command composes this file with its overrides (objdis <command> key=value ...).
# Each default is written once, in its settings dataclass, with a comment saying what the key means: `objdis config`
# prints every key, and objdis.cli.schema names each node's dataclass (env: objdis.task.env.EnvConfig, demo:
# objdis.cli.settings.DemoSettings, train_seg: objdis.train.seg_trainer.SegTrainSettings, ...). This file holds
# only what is not a dataclass default: the data folders, the keys without one (interpolations of the folders),
# and values that differ from it; the groups below hold the options, the profiles the sizes (a test fails when
# a YAML value repeats its field's default).
defaults:
  - schema              # the settings dataclasses' defaults (Hydra's ConfigStore, objdis.cli.schema): first of all
  - _self_              # then this file: the groups below, and the profile last of all, override it
  - reward: original    # the reward ablation: original | no_exploration | no_arm_control | no_visibility
  - dataset: tasks      # gen-dataset's job: tasks | queries | seg (conf/dataset/)
  - motion_noise: none  # presets: none | locobot (composable with the two below)
  - depth_noise: none   # none | redwood
  - mask_corruption: none  # none | missing | partial | confusion
  - agents: cpu         # objdis agents: the trained rows of the main table (conf/agents/: cpu | tiny | paper)
  - segmenter_model: conditional  # the predicted masks' model (segmenter.checkpoint): conditional | category | maskrcnn
  - object_set: all     # eval's task filter: all | seen | novel (the zero-shot table's objects, conf/object_set/)
  - model: mvole        # the policy: nomask | mdm | locmdm | mvole | armpointnav (conf/model/)
  - profile: default
  - optional dataset_profile: ${dataset}_${profile}  # e.g. dataset_profile/tasks_tiny.yaml: a profile's dataset sizes
  - mask: null          # mask=gt|pred: the policy's masks (conf/mask/; none given: perception.masks, gt)
  - trainer: null       # trainer=ppo|bc|dagger: train-policy's trainer (conf/trainer/; none given: the profile's)
                        # (these two last: they win over the profile, as key=value overrides do)

paths:                  # every data folder, defined once; the rest of the config refers to ${paths.<name>}
  data: data            # (git-ignored)
  tasks: ${paths.data}/tasks      # the task dataset: gen-dataset dataset=tasks writes it; eval reads it
  queries: ${paths.data}/queries  # the query images: gen-dataset dataset=queries writes them
  seg: ${paths.data}/seg          # the segmentation frames: gen-dataset dataset=seg writes them; train-seg reads them

eval:
  dataset_dir: ${paths.tasks}  # the task dataset evaluated (set paths.tasks to move it for gen-dataset too)

train_seg:              # objdis train-seg: the conditional segmenter (objdis.train.seg_trainer)
  out: ${out_dir}/train-seg/${profile_name}  # run folder: checkpoint.pt, model.pt, metrics.csv (resume=true continues it)
  data_dir: ${paths.seg}              # the segmentation frames (gen-dataset dataset=seg)
  queries_dir: ${paths.queries}       # the query bank the query images come from (query instances only)
  crop: 192             # px of the random square crop of a 224 frame; plus a random flip (the dataclass: whole frames)

train_policy:           # objdis train-policy (objdis.train.policy_trainer); model=..., mask=gt|pred, trainer=...
  out: ${out_dir}/train-policy/${profile_name}/${model.name}-${perception.masks}-${train_policy.trainer}
  seed: ${seed}

curves:                 # objdis curves: the snapshots of train-policy runs evaluated (eval.* sets workers, dataset)
  runs: []              # run folders (train_policy.out of each)
  labels: null          # one per run (null: the folder names)
  split: test
  episodes: 50          # the first N tasks of the split (N drawn by eval.subset_seed when set), the same for every snapshot
  title: learning curves

report:                 # objdis report: the experiments' and sweeps' results in out_dir as one Markdown report
  dir: ${out_dir}/report  # report.md and each result's folder (results.csv, pictures) copied beside it

eval_seg:               # objdis eval-seg: the segmenter on the seg test split and on ObjDis test-episode frames
  dataset_dir: ${paths.tasks}
