# @package _global_
# The paper's reward ablation (m-VOLE, GT masks): the reward with exploration, arm-control or visibility terms
# off, and the full reward. On profile=cpu every row is PPO fine-tuning of the shipped m-VOLE for the same
# frames (imitation ignores the reward), so the rows differ by the reward only.
experiment:
  name: table_reward_ablation
  table: reward_ablation
  title: "reward ablation: SR (%)"
  source: agents
  rows: [mvole-gt-ppo-no-arm-control, mvole-gt-ppo-no-exploration, mvole-gt-ppo-no-visibility, mvole-gt-ppo]
