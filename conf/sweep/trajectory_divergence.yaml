# @package _global_
# The paper's trajectory-divergence figure: how far the agent's believed position (its odometry under LoCoBot
# motion noise, multiplier 0.1..1) is from the true one, at the end of the episode and on average (m), for
# m-VOLE (GT masks), with its SR beside (objdis ablate sweep=trajectory_divergence). As the paper draws them,
# the true and believed paths of one episode on the top-down map, per multiplier: paths.png (eval.paths=1).
sweep:
  name: trajectory_divergence
  title: trajectory divergence
  x: env.motion_noise
  series: eval.agent
  metrics: [belief_error_final, belief_error_mean, SR]
  eval: [eval.paths=1]  # plus the agents' profile and test tasks (agents.eval)
hydra:
  sweeper:
    params:
      eval.agent: mvole-gt
      env.motion_noise: 0.1,0.2,0.4,0.6,0.8,1.0
