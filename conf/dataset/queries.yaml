# Query images: `objdis gen-dataset dataset=queries` (objdis.data.queries; read by objdis.task.queries):
# canonical crops of each category's query instances (never placed in task kitchens) rendered in the training
# segmentation kitchens.
name: queries                   # which generator runs (tasks | queries | seg)
out: ${paths.queries}           # output folder: <Category>/<k>.png + manifest.json (paths.queries)
kitchen_size: ${env.kitchen_size}  # full kitchens, tiny ones under profile=tiny
kitchens: null                  # segmentation kitchen ids to draw from (train split 1001-1080); null = all, seeded order
kitchens_per_split: null        # or only the first N of that seeded order (more are used if a crop cannot be made)
per_category: 8                 # crops per category (an episode draws one per role, as the original)
seed: 0                         # kitchen order and camera draws
size: 224                       # px, side of a crop (the policy's query-image input, the original's 224)
render: 448                     # px, side of the render a crop is cut from (objects span about half of it)
margin: 10                      # px around the object's mask bounding box before squaring
distance: [0.5, 0.9]            # m, camera distance to the object
elevation: [20.0, 45.0]         # deg, camera elevation above the object
coverage: 0.5                   # share of the render's width the object's diameter spans (sets the fov)
tries: 40                       # camera draws per crop before moving on to the next kitchen
