# @package train_policy
# trainer=bc: behaviour cloning, the privileged expert's actions executed (objdis.train.imitation; beyond the paper).
trainer: bc
