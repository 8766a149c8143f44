# @package _global_
# Tiny: everything runs in seconds (tests, quickstart). Small kitchens, 64x64 images, short rollouts.
# The datasets' tiny sizes: conf/dataset_profile/<dataset>_tiny.yaml.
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
  steps: 200
  strip_frames: 4
  view_height: 224      # the demo renders at demo.render (224): a picture a person can read
eval:
  episodes: 4
  workers: 1
bench:
  steps: 20
  processes: 2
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
