"""TMDC Console: tune, dry-run and review the TMDC quadrotor controller.

The controller core (``tmdc_console.core``) is importable on its own; everything heavy
(PyBullet, viser, FastAPI, pymavlink, rosbags) lives in other subpackages and is imported only
when used.
"""

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .core import AxisMode, Command, Controller, Estimate, GainError, Gains, Setpoint, make_controller

__version__ = "0.1.0"
_CORE = {"AxisMode", "Command", "Controller", "Estimate", "GainError", "Gains", "Setpoint", "make_controller"}


def __getattr__(name: str) -> Any:
    # The core is imported on first use: a quick look at a flight log (``logs info``) does not
    # pay for the controller's gain models.
    if name in _CORE:
        value = getattr(import_module(".core", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["AxisMode", "Command", "Controller", "Estimate", "GainError", "Gains", "Setpoint", "make_controller", "__version__"]
