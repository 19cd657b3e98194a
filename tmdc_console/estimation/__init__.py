"""Onboard sensing and estimation: simulated sensors, the EKF and the land detector."""

from ..compiled import honour_environment

honour_environment()  # TMDC_PURE_PYTHON=1: the Python sources of the compiled modules

from .ekf import PositionEkf  # noqa: E402
from .land_detector import LandDetector  # noqa: E402
from .sensors import SensorSuite  # noqa: E402

__all__ = ["LandDetector", "PositionEkf", "SensorSuite"]
