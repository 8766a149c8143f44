"""MJCF conventions shared by every generated file: collision bits, geom groups, default classes.

Collision filtering (MuJoCo: two geoms may touch when (contype1 & conaffinity2) or (contype2 & conaffinity1)):

| bit | who                                   | contype | conaffinity           |
|-----|---------------------------------------|---------|-----------------------|
| 1   | fixed structure (walls, counters, ..) | 1       | 2 | 4 (objects, robot) |
| 2   | loose objects (free bodies)           | 2       | 1 | 2 | 4            |
| 4   | the robot's collision geoms           | 4       | 1 | 2                 |

So the robot never collides with itself, structure never with structure, everything else can.

Geom groups (what each render pass shows):

| group | what                                   | ego RGB | gripper-free RGB | segmentation | demo views |
|-------|----------------------------------------|---------|------------------|--------------|------------|
| 0     | structure and objects (visual+collide) | yes     | yes              | yes          | yes        |
| 1     | robot body visuals (base, mast, head)  | no      | no               | no           | yes        |
| 2     | robot arm and gripper visuals          | yes     | no               | yes          | yes        |
| 3     | collision-only geoms                   | no      | no               | no           | no         |
"""

SNAP_ZERO = 5e-7  # numbers written smaller than this are written as 0 (the 1e-17 noise of trigonometry)


def num(v: float, snap: float = SNAP_ZERO) -> str:
    """A number as MJCF text: 6 significant digits, |v| < ``snap`` written as 0."""
    v = float(v)
    return "0" if abs(v) < snap else f"{v:.6g}"


def vec(vs, snap: float = SNAP_ZERO) -> str:
    """Numbers as one MJCF attribute value ("x y z")."""
    return " ".join(num(v, snap) for v in vs)


STRUCTURE_BIT = 1
OBJECT_BIT = 2
ROBOT_BIT = 4

GROUP_WORLD = 0
GROUP_ROBOT_BODY = 1
GROUP_ROBOT_ARM = 2
GROUP_COLLISION = 3
GROUP_CEILING = 4  # drawn in the robot's views, hidden from the top-down and demo cameras above the room

# Default classes used by the kitchen and object generators. The robot's own classes live in
# assets/robot.xml (menagerie style: the robot file is self-contained).
DEFAULTS_XML = f"""
  <default>
    <default class="structure">
      <geom type="box" contype="{STRUCTURE_BIT}" conaffinity="{OBJECT_BIT | ROBOT_BIT}"
            group="{GROUP_WORLD}" friction="0.9 0.005 0.0001" solref="0.005 1"/>
    </default>
    <default class="decor">
      <geom type="box" contype="0" conaffinity="0" group="{GROUP_WORLD}"/>
    </default>
    <default class="object">
      <geom contype="{OBJECT_BIT}" conaffinity="{STRUCTURE_BIT | OBJECT_BIT | ROBOT_BIT}"
            group="{GROUP_WORLD}" condim="4" friction="0.9 0.02 0.001" solref="0.005 1"/>
    </default>
    <default class="object_visual">
      <geom contype="0" conaffinity="0" group="{GROUP_WORLD}" density="0"/>
    </default>
  </default>
"""
