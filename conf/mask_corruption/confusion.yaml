# @package perception.corruption
# Category confusion: with probability p the target's mask is replaced by a random other object's mask in the frame
# (the paper's p in {0, .1, .2, .3, .6, .9}).
kind: confusion
p: 0.3
