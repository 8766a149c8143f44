# The ObjDis-v0 env (objdis.task.env.EnvConfig). Facts from the original unless noted.
width: 224              # head camera (the original's 224x224)
height: 224
sensors: [rgb, depth, segmentation, source_mask, destination_mask, relative_agent_pose, hand_position, arm_pointnav, pickup]
                        # the observations built (objdis.task.sensors); add rgb_gripper_free for predicted-mask
                        # models, query_source + query_destination with queries_dir
split: train            # kitchens sampled when no task is given
kitchen_size: full      # full | tiny (small kitchens for fast tests)
categories: [Apple, Bread, Tomato, Lettuce, Pot, Mug, Potato, Pan, Egg, Spatula, Cup, SoapBottle]
horizon: 30.0           # camera pitch of sampled start poses (deg, down)
max_steps: 200          # the original's episode length
dataset_dir: null       # e.g. ${paths.tasks}: sample training tasks from the dataset's pools (the original's way);
                        # null = the kitchens' own placements and random start poses
queries_dir: null       # e.g. ${paths.queries}: the images the query_source / query_destination sensors draw
query_size: 224         # px of the query images (the original's 224)
expert_labels: false    # true: info["expert_action"], the privileged expert's action (imitation / DAgger labels)
settle_seconds: 1.0     # physics after object placement, before the disturbance snapshot (the original's 1 s)
kitchens_kept: 20       # kitchens kept loaded per env (~12 MB each): a reset in one costs ~0.02 s, not ~0.1 s
motion_noise: 0.0       # LoCoBot motion-noise multiplier on the odometry (the paper's Fig. 5 x axis, 0..1): the
                        # robot moves exactly, its belief pose drifts; 0 = exact odometry
motion_noise_units: habitat  # habitat: the sample in m / rad (x=1 ~ noise as large as the 20 cm step, the paper's
                        # reading) | mvole_code: the released m-VOLE code's 0.01 m / 1 deg (~100x smaller)
motion:
  base_speed: 0.5       # m/s: pushes happen at a LoCoBot's speed
  turn_speed_deg: 90.0
  arm_speed: 0.3
  check_points: 4       # collision checks along each motion
  settle_max_s: 0.5     # physics after a motion while objects still move
  always_simulate: false  # true: run physics substeps even when nothing is near (slower, same result)
  sleep: true           # MuJoCo island sleeping: objects at rest cost nothing until touched
