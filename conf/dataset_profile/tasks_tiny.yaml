# @package _global_
# profile=tiny for dataset=tasks (Hydra's specialization: chosen by ${dataset}_${profile} in config.yaml).
dataset:
  kitchens_per_split: 1         # kitchens 1, 21, 26
  placements_per_category: 6    # pool size
  start_poses: 20               # start poses per kitchen
  workers: 1                    # in-process: no spawn start-up
