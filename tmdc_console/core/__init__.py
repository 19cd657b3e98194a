"""The TMDC controller core: pure numbers in, numbers out -- no I/O, no globals, no wall clock.

The same core runs in the simulator, against hardware over MAVLink, in log replay, and in a
user's own simulator::

    from tmdc_console.core import make_controller, Estimate, Setpoint

    ctrl = make_controller("tmdc", {"tmaf.alpha_z": 0.5})
    cmd = ctrl.update(Estimate(t=0.0, p=(0, 0, 0.5)), Setpoint.hover(z=0.5))
    cmd.thrust, cmd.roll, cmd.pitch, cmd.yaw_rate   # %, rad, rad, rad/s
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .._lazy import lazy_exports
from ..compiled import honour_environment
from .preset_names import PRESET_NAMES

honour_environment()  # TMDC_PURE_PYTHON=1: the Python sources of the compiled modules

if TYPE_CHECKING:
    from .controller import PRESETS, Controller, Preset, preset_for
    from .gains import GRAVITY, GainError, Gains, GainSpec, block_names, spec, specs
    from .types import AxisMode, Command, Diagnostics, Estimate, Setpoint

# numpy and pydantic load on first use of a name, not on `import tmdc_console.core`
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **dict.fromkeys(("PRESETS", "Controller", "Preset", "preset_for"), ".controller"),
        **dict.fromkeys(("GRAVITY", "GainError", "Gains", "GainSpec", "block_names", "spec", "specs"), ".gains"),
        **dict.fromkeys(("AxisMode", "Command", "Diagnostics", "Estimate", "Setpoint"), ".types"),
    },
)

__all__ = [
    "GRAVITY",
    "PRESETS",
    "PRESET_NAMES",
    "AxisMode",
    "Command",
    "Controller",
    "Diagnostics",
    "Estimate",
    "GainError",
    "GainSpec",
    "Gains",
    "Preset",
    "Setpoint",
    "block_names",
    "make_controller",
    "preset_for",
    "spec",
    "specs",
]


def make_controller(preset: str = "tmdc", gains: Gains | dict[str, Any] | None = None) -> Controller:
    """Build a controller by preset name (``tmdc``, ``tmaf-gt``, ``da``, ``mi``, ``px4-hte``).

    ``gains`` is a :class:`Gains` or a mapping of dotted keys to values
    (``{"tmaf.alpha_z": 0.5}``) applied over the paper's defaults; refused values raise
    :class:`GainError` naming the field and its range.
    """
    from .controller import Controller
    from .gains import Gains

    if preset not in PRESET_NAMES:
        raise ValueError(f"unknown preset {preset!r}; choose one of {', '.join(PRESET_NAMES)}")
    if gains is None or isinstance(gains, Gains):
        g = gains or Gains()
    else:
        g = Gains.from_flat(dict(gains))
    return Controller(preset, g)
