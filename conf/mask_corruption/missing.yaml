# @package perception.corruption
# Missing masks: each frame's mask is kept with probability p, else zeroed (the paper's p in {0, .1, .3, .6, .9, 1}).
kind: missing
p: 0.6
