# @package agents
# The paper's main table at its scale: every row trained from scratch by DD-PPO for 20M frames at 224 px on
# GPUs (profile=paper), the predicted-mask rows with the segmenter's masks during training too. A GPU cluster's
# work: `objdis agents run agents=paper` runs one row after another in one process; for DD-PPO across GPUs run
# each row's printed train-policy command under torchrun (objdis agents table then collects them).
profile: paper
ship_dir: ${out_dir}/agents/paper/ship   # paper-scale weights are not committed
out: ${out_dir}/agents/paper
eval:                         # all 1,110 test tasks
  episodes: null
  subset_seed: null
  workers: 8
rows:
  mvole-gt: {paper_row: 8, train: [model=mvole, mask=gt, trainer=ppo]}
  armpointnav-gt: {paper_row: 7, train: [model=armpointnav, mask=gt, trainer=ppo]}
  locmdm-gt: {paper_row: 6, train: [model=locmdm, mask=gt, trainer=ppo]}
  mdm-gt: {paper_row: 5, train: [model=mdm, mask=gt, trainer=ppo]}
  nomask: {paper_row: 1, train: [model=nomask, mask=gt, trainer=ppo]}
  mvole-pred: {paper_row: 4, train: [model=mvole, mask=pred, trainer=ppo]}
  locmdm-pred: {paper_row: 3, train: [model=locmdm, mask=pred, trainer=ppo]}
  mdm-pred: {paper_row: 2, train: [model=mdm, mask=pred, trainer=ppo]}
  random: {policy: random}
  expert: {policy: expert, note: "privileged: knows where every object is"}
