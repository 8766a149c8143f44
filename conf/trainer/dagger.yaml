# @package train_policy
# trainer=dagger: imitation with the expert's actions executed with probability beta, annealed to 0
# (train_policy.imitation.*; objdis.train.imitation; beyond the paper).
trainer: dagger
