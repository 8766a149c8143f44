# @package _global_
# The paper's motion-noise figure: the LoCoBot odometry-noise multiplier 0..1 (the robot moves exactly, its
# belief pose drifts), m-VOLE (GT masks) against ArmPointNav (the paper's "modified to incorporate the same noise
# model": its GT target vector is the target's true start-frame position seen from the belief pose, so the same
# odometry drift moves it; objdis.task.sensors.agent.hand_and_target) (objdis ablate sweep=motion_noise).
sweep:
  name: motion_noise
  title: motion noise
  x: env.motion_noise
  series: eval.agent
  metrics: [SR, PU, SRwD]
  eval: []  # the agents' profile and test tasks (agents.eval)
  identity: {env.motion_noise: 0.0}  # no noise (as trained): the agent's own test evaluation (its record reused)
hydra:
  sweeper:
    params:
      eval.agent: mvole-gt,armpointnav-gt
      env.motion_noise: 0.0,0.2,0.4,0.6,0.8,1.0
