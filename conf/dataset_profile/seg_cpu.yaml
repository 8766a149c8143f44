# @package _global_
# profile=cpu for dataset=seg: sized so gen-dataset dataset=seg (~5 min) plus train-seg (~45 min) take about an
# hour on a 2-core machine: 8,000 / 800 / 800 frames.
dataset:
  frames_per_kitchen: [100, 40, 40]
  layouts: 5
