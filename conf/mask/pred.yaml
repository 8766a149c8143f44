# @package perception
# mask=pred: the trained segmenter's masks (segmenter.checkpoint) on the gripper-free frame with the episode's
# query images.
masks: predicted
