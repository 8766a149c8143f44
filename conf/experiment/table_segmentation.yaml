# @package _global_
# The paper's segmentation ablation: m-VOLE with predicted masks from a detector (the paper: Mask R-CNN) against
# the conditional segmenter's. Here the detector is the category-conditioned segmenter (same trunk and decoder,
# a learnt embedding of the 12 categories instead of the query image: segmenter_model=category, trained by
# train-seg train_seg.condition=category); the same m-VOLE policy is evaluated with each (the paper trained one
# per input). torchvision's Mask R-CNN does not import beside the pinned CPU torch.
experiment:
  name: table_segmentation
  table: segmentation
  title: "segmentation input: SR (%)"
sweep:
  name: table_segmentation
  eval: []              # the agents' profile and test tasks (agents.eval)
  identity: {segmenter_model: conditional}  # the row's own segmenter: its own test evaluation (record reused)
hydra:
  sweeper:
    params:
      eval.agent: mvole-pred
      segmenter_model: category,conditional
