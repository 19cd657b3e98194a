"""TMDC Console: tune, dry-run and review the TMDC quadrotor controller.

The controller core (``tmdc_console.core``) is importable on its own; everything heavy
(PyBullet, viser, FastAPI, pymavlink, rosbags) lives in other subpackages and is imported only
when used.
"""

from typing import TYPE_CHECKING

from ._lazy import lazy_exports

if TYPE_CHECKING:
    from .core import AxisMode, Command, Controller, Estimate, GainError, Gains, Setpoint, make_controller

__version__ = "0.1.0"
__getattr__, __dir__ = lazy_exports(
    __name__,
    dict.fromkeys(
        ("AxisMode", "Command", "Controller", "Estimate", "GainError", "Gains", "Setpoint", "make_controller"), ".core"
    ),
)

__all__ = ["AxisMode", "Command", "Controller", "Estimate", "GainError", "Gains", "Setpoint", "make_controller", "__version__"]
