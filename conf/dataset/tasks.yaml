# The task dataset: `objdis gen-dataset dataset=tasks` (objdis.data.tasks; format in objdis.task.dataset).
name: tasks                     # which generator runs (tasks | queries | seg)
out: ${paths.tasks}             # output folder (paths.tasks: data/tasks, data/tasks-tiny under profile=tiny)
kitchen_size: ${env.kitchen_size}  # full kitchens, tiny ones under profile=tiny (the env must load the same)
kitchens: null                  # task kitchen ids (1-30); null = all 30: train 1-20, val 21-25, test 26-30
kitchens_per_split: null        # or the first N kitchens of each split (profile=tiny: 1 -> kitchens 1, 21, 26)
placements_per_category: 400    # pool size per category and kitchen (~9 min for all 30 kitchens on 2 cores)
start_poses: 130                # start poses kept per kitchen (the original's ~130 per scene)
workers: 2                      # processes, one kitchen at a time each (a 2-core machine)
seed: 0                         # every draw of the generator and of the fixed sets derives from it
min_distance: 1.0               # m, horizontal source-destination distance of a task (the original's > 1.0 m)
start_clearance: 0.6            # m, start pose to source and destination: the robot never starts inside one
per_pair: 2                     # fixed val/test tasks per ordered category pair and kitchen (the original's 2)
rare_per_pair: 1                # ... and 1 where Egg or Spatula is involved (5 x (90*2 + 42) = 1110 per split)
grid: 0.25                      # m, lattice of reachable poses (the original's THOR grid)
horizon: 30.0                   # deg, camera pitch of start poses (the original's 30 down)
view_distance: 2.5              # m, a placement must be visible from a reachable pose this close
grasp_distance: 1.0             # m, radius of base positions searched for a pose that can grasp the object
min_headroom: 0.6               # m free above an object's top on its receptacle: room to reach down and lift
                                # (rules out shelf levels, which the privileged expert mostly failed on)
settle_seconds: 1.0             # s of physics before the stability check (the original's 1 s after placing)
max_move: 0.01                  # m, a stable placement moves less than this while settling
max_tilt_deg: 15.0              # deg, ... and stays this upright
overlap_tol: 0.001              # m, deepest contact allowed with another object or structure when placed
max_tries_factor: 8             # candidates tried per category: factor x placements (crowded kitchens stop short)
min_tries: 300                  # ... but at least this many (small pools in tiny configs)
