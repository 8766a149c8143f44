# @package _global_
# profile=tiny for dataset=seg: one kitchen per split, a few frames each.
dataset:
  kitchens_per_split: 1         # kitchens 1001, 1081, 1101
  frames_per_kitchen: [12, 4, 4]
  layouts: 2
  workers: 1                    # in-process: no spawn start-up
