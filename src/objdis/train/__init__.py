"""Training and its evaluation: the episode loop shared by `objdis eval` and (next) the trainer."""
