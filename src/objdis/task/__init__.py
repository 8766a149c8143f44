"""The task layer: ObjDis episodes, the Gymnasium env, sensors, rewards, metrics, the dataset and the expert.

Importing this package registers `ObjDis-v0` with Gymnasium:
`gymnasium.make("objdis.task:ObjDis-v0", kitchen_size="tiny", max_steps=300)`. Every `EnvConfig`
field is a keyword; the env truncates an episode itself at `max_steps` (default 200, the
original's), so the registration adds no TimeLimit of its own. `expert_labels=True` adds the
`ExpertLabels` wrapper (objdis.task.factory.create_env).
"""

import gymnasium

if "ObjDis-v0" not in gymnasium.registry:
    gymnasium.register(id="ObjDis-v0", entry_point="objdis.task.factory:create_env")
