# The original m-VOLE reward: objdis.task.reward.RewardConfig's defaults (each term has a weight and a switch).
