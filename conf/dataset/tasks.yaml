# The task dataset: `objdis gen-dataset dataset=tasks` (objdis.data.tasks; format in objdis.task.dataset). Its keys
# and their defaults: objdis.data.jobs.TasksJob, objdis.data.placements.KitchenSettings, objdis.data.tasks.TaskSetSettings.
defaults:
  - /schema/dataset/tasks@_here_  # those defaults (objdis.cli.schema), then this file
  - _self_

out: ${paths.tasks}             # output folder (paths.tasks: data/tasks, data/tasks-tiny under profile=tiny)
kitchen_size: ${env.kitchen_size}  # full kitchens, tiny ones under profile=tiny (the env must load the same)
