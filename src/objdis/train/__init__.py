"""Training and its evaluation: the episode loop of `objdis eval` (`evaluate`), the policy trainer
(`policy_trainer`: PPO, bc, dagger, DD-PPO) with its parts (`vec_env`, `rollout`, `ppo`, `imitation`,
`distributed`, `metrics_log`, `env_stack`, `bench`), and the segmenter's trainer (`seg_trainer`)."""
