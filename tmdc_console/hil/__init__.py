"""Hardware in the loop over MAVLink (pymavlink; MAVLink 2; UDP, TCP, serial).

- :class:`MavlinkPlant` -- the plant interface on a MAVLink link: TMDC's commands go out as
  SET_ATTITUDE_TARGET (offboard attitude), state comes in as ATTITUDE / LOCAL_POSITION_NED or
  ODOMETRY / HIGHRES_IMU or SCALED_IMU. Dry run by default. ``MavlinkPlant.from_profile(path_or_url)``.
- :class:`LinkStatus` (``plant.status()``) and the actions ``arm(confirm=True)``, ``disarm()``,
  ``kill()``, ``reconnect()``, ``set_dry_run()`` -- what a UI needs.
- :class:`HilWorld` -- HIL simulation: the PyBullet vehicle as a flight controller's world.
- :class:`HilSession` -- a headless flight of a scenario through the link (``tmdc-console hil fly``).
- :class:`TlogReplay` -- a recorded ``session.tlog`` as a plant.
- the PX4-style test vehicle at the other end of the link is not part of this package:
  :mod:`tmdc_console.testvehicle` (``python -m tmdc_console.testvehicle``, ``tmdc-console hil vehicle``).

NED/FRD <-> ENU/FLU conversions live only in :mod:`.frames`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:
    from .async_recorder import AsyncRecorder
    from .link import LinkError, MavLink, TlogWriter, read_tlog
    from .plant import MavlinkPlant
    from .profile import LinkProfile, ProfileError, load_profile, resolve_profile
    from .session import HilResult, HilSession
    from .state import StateDecoder, TlogReplay
    from .status import ArmingRefused, Failsafe, LinkState, LinkStatus
    from .world import HilWorld

# pymavlink, and PyBullet for the simulation parts, load on first use
__getattr__, __dir__ = lazy_exports(
    __name__,
    {
        **dict.fromkeys(("LinkError", "MavLink", "TlogWriter", "read_tlog"), ".link"),
        **dict.fromkeys(("ArmingRefused", "Failsafe", "LinkState", "LinkStatus"), ".status"),
        "MavlinkPlant": ".plant",
        **dict.fromkeys(("LinkProfile", "ProfileError", "load_profile", "resolve_profile"), ".profile"),
        **dict.fromkeys(("StateDecoder", "TlogReplay"), ".state"),
        **dict.fromkeys(("HilSession", "HilResult"), ".session"),
        "AsyncRecorder": ".async_recorder",
        "HilWorld": ".world",
    },
)

__all__ = [
    "ArmingRefused",
    "AsyncRecorder",
    "Failsafe",
    "HilResult",
    "HilSession",
    "HilWorld",
    "LinkError",
    "LinkProfile",
    "LinkState",
    "LinkStatus",
    "MavLink",
    "MavlinkPlant",
    "ProfileError",
    "StateDecoder",
    "TlogReplay",
    "TlogWriter",
    "load_profile",
    "read_tlog",
    "resolve_profile",
]
