# @package _global_
# Paper: the original's settings (224x224, full kitchens); meant for a GPU cluster for training.
profile_name: paper
