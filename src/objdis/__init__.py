"""objdis: Object Displacement and m-VOLE on MuJoCo.

Pipeline (arrows point one way): sim -> task -> perception -> policy -> train -> experiments -> cli.
"""

import os

# MuJoCo picks its GL backend at import time; headless EGL is the default here (llvmpipe on CPU
# machines, the NVIDIA driver where one exists). A user may still set MUJOCO_GL=osmesa|glfw.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
