"""The task layer: ObjDis episodes, the Gymnasium env, rewards, metrics, the dataset and the expert."""
