# objdis root config. Every command composes this file with its overrides (objdis <command> key=value ...).
defaults:
  - _self_              # this file first: the groups below, and the profile last of all, override it
  - env: default
  - reward: original
  - dataset: tasks
  - profile: default
  - optional dataset_profile: ${dataset}_${profile}  # e.g. dataset_profile/tasks_tiny.yaml: a profile's dataset sizes

seed: 0                 # seeds env sampling and rollouts
scene: null             # kitchen id: 1-30 task kitchens (train 1-20, val 21-25, test 26-30), 1001-1120 segmentation kitchens
source: null            # source category for demo (null = sampled), e.g. Apple
destination: null       # destination category for demo (null = sampled), e.g. Pot
out_dir: outputs        # run folders go here: <out_dir>/<command>/<time>/, and <command>/latest

paths:                  # every data folder, defined once; the rest of the config refers to ${paths.<name>}
  data: data            # (git-ignored)
  tasks: ${paths.data}/tasks      # the task dataset: gen-dataset dataset=tasks writes it; eval reads it
  queries: ${paths.data}/queries  # the query images: gen-dataset dataset=queries writes them
  # next: seg (the segmentation frames, issue 7) and checkpoints (trained policies, issue 8) go here

demo:
  steps: 200            # episode steps to roll out (the episode ends earlier on success)
  policy: expert        # expert (the privileged planner) | random
  fps: 5                # video frame rate
  strip_frames: 6       # frames in the PNG strip
  view_height: 224      # height of each panel in the video / strip
  render: 224           # px of the robot's camera during the demo (env.width/height are set to it)
  estimate: true        # draw m-VOLE's location estimate of the current target (yellow cross; GT masks, gated)

eval:
  policy: random        # random | expert (trained models: later issues)
  split: val            # val | test: the fixed task sets of the dataset
  episodes: null        # null = the whole split (~1,100); N = the first N tasks
  workers: 2            # processes, one env each
  random_prefix: 0      # K uniform random actions first, then the policy takes over (K more steps allowed):
                        # how well the expert recovers from states a learner leaves (issue 11)
  dataset_dir: ${paths.tasks}  # the task dataset evaluated (set paths.tasks to move it for gen-dataset too)

bench:
  steps: 200            # env steps timed per measurement
  processes: 2          # N for the multi-process measurement (one renderer per process)
  resolutions: [224, 128]
  physics_steps: 2000   # raw mj_step calls timed
