"""The emulated flight controller below TMDC: attitude P, rate PID and a quad-X mixer.

Its law lives in :mod:`tmdc_console.plants.dynamics` (compiled with the rest of the per-step
path); this module keeps the name other code imports it by.
"""

from .dynamics import FlightController

__all__ = ["FlightController"]
