"""Plants the controller flies: the PyBullet vehicle, a MAVLink vehicle, a log replay.

All sit behind :class:`tmdc_console.plants.base.Plant`, so the loop, recorder and console do not
care which one is connected.
"""

from ..compiled import honour_environment

honour_environment()  # TMDC_PURE_PYTHON=1: the Python sources of the compiled modules

from .base import Plant, TruthState  # noqa: E402

__all__ = ["Plant", "TruthState"]
