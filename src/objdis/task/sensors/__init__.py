"""Observations as sensors (habitat-lab's model): one small class per observation, keyed by the name
the env config lists in `sensors`. The env builds exactly the listed ones, renders each pass they
need once per step, and asks each for its value.

Every module of this package is imported here, so a sensor registers itself where it is defined:
adding one is a class with `@register` in any module of this folder plus its name in the config.
The observation table is in `objdis.task.env`'s docstring.
"""

import importlib
import pkgutil

from objdis.task.sensors.base import (
    RENDER_OUTPUTS,
    SENSORS,
    Sensor,
    StepView,
    build_sensors,
    check_sensor_names,
    register,
)

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

__all__ = ["RENDER_OUTPUTS", "SENSORS", "Sensor", "StepView", "build_sensors", "check_sensor_names", "register"]
