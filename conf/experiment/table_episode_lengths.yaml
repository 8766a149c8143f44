# @package _global_
# The paper's episode-length table: ArmPointNav against m-VOLE (GT masks): EpLen to pickup, EpLen of the
# successes, SRwD, from the agents pipeline's evaluations.
experiment:
  name: table_episode_lengths
  table: episode_lengths
  title: "episode lengths (steps)"
  source: agents
  rows: [armpointnav-gt, mvole-gt]
