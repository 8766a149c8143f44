# @package perception
# mask=gt: the env's instance masks through the original's gate (perception.masks=gt, the default).
