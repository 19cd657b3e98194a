"""The one interface every plant implements, and the ground-truth sample it reports.

Frames: world FLU/ENU (z up, origin at the take-off position of the body origin), body FLU.
Units SI; quaternions (w, x, y, z) rotate body vectors into the world.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from ..core.types import Command, Estimate


@dataclass(frozen=True)
class TruthState:
    """What really happened at time ``t`` (s), for metrics and recordings -- never fed back.

    p: body-origin position (m, world). v: velocity (m/s, world). a: linear acceleration
    without gravity (m/s^2, world). quat: attitude (w, x, y, z). omega: body rates (rad/s, FLU).
    rotor_thrust: per-rotor thrust (N). mass: total mass incl. payloads (kg). contact: touching
    the ground, a wall or the ceiling. The vectors are numpy arrays, or tuples of floats where
    a plant is asked for them (``PyBulletPlant.truth(arrays=False)``).
    """

    t: float
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    quat: np.ndarray
    omega: np.ndarray
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_thrust: np.ndarray = field(default_factory=lambda: np.zeros(4))
    mass: float = 0.0
    contact: str = ""

    def __init__(
        self,
        t: float,
        p: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        quat: np.ndarray,
        omega: np.ndarray,
        rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
        rotor_thrust: np.ndarray | None = None,
        mass: float = 0.0,
        contact: str = "",
    ) -> None:
        # written out, as Estimate's: one per controller call while recording
        rotor_thrust = np.zeros(4) if rotor_thrust is None else rotor_thrust
        self.__dict__.update(
            t=t, p=p, v=v, a=a, quat=quat, omega=omega, rpy=rpy, rotor_thrust=rotor_thrust, mass=mass, contact=contact
        )


@dataclass
class Crash:
    """Why and when (plant time, s) a simulated flight ended."""

    t: float
    reason: str


class Plant(ABC):
    """A vehicle the loop can fly. Time is the plant's own: simulated seconds for a simulator,
    the link's clock for hardware, the log's for a replay."""

    #: short name shown in the UI and recorded in provenance
    kind: str = "plant"

    @property
    @abstractmethod
    def time(self) -> float:
        """Current plant time (s)."""

    @abstractmethod
    def advance(self, t: float) -> None:
        """Run the plant until time ``t`` (s): step physics, or wait for the link, or read the log."""

    @abstractmethod
    def estimate(self) -> Estimate:
        """The state estimate the controller is allowed to see, stamped with the current time."""

    @abstractmethod
    def command(self, cmd: Command) -> None:
        """Hand a controller command to the vehicle's attitude interface."""

    def truth(self) -> TruthState | None:
        """Ground truth where the plant knows it (simulation); None for hardware."""
        return None

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (physics server, link)."""
