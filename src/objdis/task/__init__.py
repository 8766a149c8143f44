"""The task layer: ObjDis episodes, the Gymnasium env, rewards, metrics, the dataset and the expert.

Importing this package registers `ObjDis-v0` with Gymnasium:
`gymnasium.make("objdis.task:ObjDis-v0", kitchen_size="tiny")`.
"""

import gymnasium

if "ObjDis-v0" not in gymnasium.registry:
    gymnasium.register(id="ObjDis-v0", entry_point="objdis.task.env:ObjDisEnv", max_episode_steps=200)
