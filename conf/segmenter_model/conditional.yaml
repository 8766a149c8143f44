# @package segmenter
# The conditional segmenter (query image + scene, the paper's): train-seg's model.
checkpoint: ${train_seg.out}/model.pt
