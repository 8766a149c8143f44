# Query images: `objdis gen-dataset dataset=queries` (objdis.data.queries; read by objdis.task.queries):
# canonical crops of each category's query instances (never placed in task kitchens) rendered in the training
# segmentation kitchens. Its keys and their defaults: objdis.data.jobs.QueriesJob, objdis.data.queries.QuerySettings.
defaults:
  - /schema/dataset/queries@_here_  # those defaults (objdis.cli.schema), then this file
  - _self_

out: ${paths.queries}           # output folder: <Category>/<k>.png + manifest.json (paths.queries)
kitchen_size: ${env.kitchen_size}  # full kitchens, tiny ones under profile=tiny
