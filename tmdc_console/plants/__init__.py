"""Plants the controller flies: the PyBullet vehicle, a MAVLink vehicle, a log replay.

All sit behind :class:`tmdc_console.plants.base.Plant`, so the loop, recorder and console do not
care which one is connected.
"""

from .base import Plant, TruthState

__all__ = ["Plant", "TruthState"]
