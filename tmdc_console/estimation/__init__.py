"""Onboard sensing and estimation: simulated sensors, the EKF and the land detector."""

from .ekf import PositionEkf
from .land_detector import LandDetector
from .sensors import SensorSuite

__all__ = ["LandDetector", "PositionEkf", "SensorSuite"]
