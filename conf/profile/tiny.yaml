# @package _global_
# Tiny: everything runs in seconds (tests, quickstart). Small kitchens, 64x64 images, short rollouts.
# The datasets' tiny sizes: conf/dataset_profile/<dataset>_tiny.yaml. The demo keeps its 224 px render and panels
# (demo.render, demo.view_height): a picture a person can read.
profile_name: tiny
paths:
  tasks: ${paths.data}/tasks-tiny      # never overwrites the full datasets
  queries: ${paths.data}/queries-tiny
  seg: ${paths.data}/seg-tiny
env:
  width: 64
  height: 64
  kitchen_size: tiny
demo:
  strip_frames: 4
eval:
  episodes: 4
  workers: 1
bench:
  steps: 20
  resolutions: [64]
  physics_steps: 200
train_seg:
  epochs: 1
  batch_size: 4
  crop: 64
  query_size: 64
  query_fusion: global
  val_frames: 4
eval_seg:
  episodes: 1
  val_frames: 4
model:                  # the network at a size that trains in seconds (tests, quickstart)
  image_size: 64
  hidden: 64
  embed: 64
train_policy:
  num_envs: 2
  workers: 0             # the envs step in this process: no spawn start-up (~2.5 s a run)
  frames: 128
  checkpoint_minutes: 1.0
  ppo:
    rollout: 16
  imitation:
    forcing_frames: 0
    anneal_frames: 2000
