# @package _global_
# profile=tiny for dataset=queries (Hydra's specialization: chosen by ${dataset}_${profile} in config.yaml).
dataset:
  kitchens_per_split: 1         # crops from the first segmentation kitchen of the seeded order
  per_category: 2               # crops per category
  render: 256                   # px of the render a crop is cut from
