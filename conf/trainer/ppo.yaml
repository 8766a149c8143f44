# @package train_policy
# trainer=ppo: recurrent PPO with GAE (the paper's; objdis.train.ppo, its hyperparameters train_policy.ppo.*).
trainer: ppo            # the default, said again: it overrides a profile's trainer (profile=cpu: dagger)
