"""The simulator layer: MuJoCo kitchens, objects, the robot, rendering. Knows nothing of tasks or policies."""
