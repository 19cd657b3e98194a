"""Link profiles: how to reach a flight controller and what is allowed to happen on the link.

A profile is a YAML file (``hil/*.yaml``; see ``hil/udp_loopback.yaml`` for every key)::

    name: udp_loopback
    url: udpin:127.0.0.1:14540      # udpin/udpout/tcp/tcpin HOST:PORT, or serial /dev/ttyACM0
    peer: 127.0.0.1:14580            # udpin only: the vehicle's address (default: the first one heard)
    baud: 921600                     # serial only
    source_system: 1                 # the companion shares the autopilot's system id ...
    source_component: 191            # ... as MAV_COMP_ID_ONBOARD_COMPUTER (PX4 companion docs)
    target_system: 1
    target_component: 1
    dialect: common
    rates: {setpoint: 100, streams: {HIGHRES_IMU: 100, ATTITUDE: 100, LOCAL_POSITION_NED: 50}}
    safety: {thrust_max: 90, max_tilt: 0.35, geofence: {x: [-2, 2], y: [-2, 2], z_max: 2.0}}
    signing: {key: ~/.config/tmdc-console/mavlink.key, link_id: 1}

Units: rates Hz, times s, thrust % of max thrust, angles rad, geofence m in the console's world
frame (ENU, origin at the take-off point). Errors raise :class:`ProfileError` naming the file and key.

The link locks to one peer: ``target_system`` / ``target_component`` (0: any component) at
``peer``, or, on ``udpin`` without ``peer``, at the address of the first autopilot HEARTBEAT
with those ids. Everyone else's frames are dropped and counted.
"""

from __future__ import annotations

import hashlib
import importlib
import ipaddress
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from ..datafiles import parse_yaml

HIL_DIR = Path(__file__).resolve().parent.parent.parent / "hil"

#: Messages the console can take its state from
STATE_MESSAGES = ("ATTITUDE", "LOCAL_POSITION_NED", "ODOMETRY", "HIGHRES_IMU", "SCALED_IMU")


class ProfileError(ValueError):
    """A link profile (or link URL) was refused; the message names the file and the key."""


class _M(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Signing(_M):
    """MAVLink 2 message signing. With a key, every frame sent is signed and unsigned or
    wrongly signed frames received are dropped (pymavlink's check, replay protection included)."""

    key: str = Field(description="key file: 32 raw bytes, 64 hex digits, or a passphrase (SHA-256 of it, as MAVProxy)")
    link_id: int = Field(1, ge=0, le=255)
    allow_unsigned: tuple[str, ...] = Field((), description="message names still accepted unsigned (e.g. RADIO_STATUS)")


class Geofence(_M):
    """A box in the console's world frame (m, ENU, origin at take-off); leaving it is a failsafe."""

    x: tuple[float, float] = (-2.0, 2.0)
    y: tuple[float, float] = (-2.0, 2.0)
    z_min: float = -0.5
    z_max: float = 2.0

    @model_validator(mode="after")
    def _ordered(self) -> Geofence:
        if self.x[0] >= self.x[1] or self.y[0] >= self.y[1] or self.z_min >= self.z_max:
            raise ValueError("each geofence range must be (low, high) with low < high")
        return self

    def contains(self, p: Any) -> bool:
        return self.x[0] <= p[0] <= self.x[1] and self.y[0] <= p[1] <= self.y[1] and self.z_min <= p[2] <= self.z_max


class Safety(_M):
    """Limits enforced before anything is sent, and the link-health timeouts."""

    thrust_min: float = Field(0.0, ge=0.0, le=100.0, description="% of max thrust")
    thrust_max: float = Field(90.0, ge=0.0, le=100.0, description="% of max thrust")
    max_tilt: float = Field(0.35, gt=0.0, le=1.0, description="rad, on roll* and pitch* each")
    max_yaw_rate: float = Field(1.0, gt=0.0, le=6.0, description="rad/s")
    geofence: Geofence = Geofence()
    link_timeout: float = Field(0.5, gt=0.0, le=10.0, description="s without accepted state -> failsafe")
    heartbeat_timeout: float = Field(3.0, gt=0.0, le=30.0, description="s without a vehicle HEARTBEAT -> failsafe")
    stale_after: float = Field(0.1, gt=0.0, le=2.0, description="s: older state is rejected and never flown on")

    @model_validator(mode="after")
    def _thrust(self) -> Safety:
        if self.thrust_min >= self.thrust_max:
            raise ValueError("thrust_min must be below thrust_max")
        return self


class Rates(_M):
    """Rates (Hz). ``streams`` are requested from the vehicle with MAV_CMD_SET_MESSAGE_INTERVAL
    (0 disables a stream)."""

    setpoint: float = Field(100.0, ge=50.0, le=500.0, description="SET_ATTITUDE_TARGET rate (>= 50 Hz)")
    heartbeat: float = Field(1.0, gt=0.0, le=10.0)
    timesync: float = Field(2.0, ge=0.0, le=50.0, description="TIMESYNC pings for the round-trip time (0: off)")
    streams: dict[str, float] = Field(
        default_factory=lambda: {
            "HIGHRES_IMU": 100.0,
            "ATTITUDE": 100.0,
            "LOCAL_POSITION_NED": 50.0,
            "EXTENDED_SYS_STATE": 5.0,
            "SYS_STATUS": 2.0,
        }
    )

    @field_validator("streams")
    @classmethod
    def _streams(cls, v: dict[str, float]) -> dict[str, float]:
        for name, hz in v.items():
            if not isinstance(hz, int | float) or not 0.0 <= hz <= 1000.0:
                raise ValueError(f"stream {name}: rate must be 0..1000 Hz, got {hz!r}")
        return v


class HilOptions(_M):
    """HIL simulation mode: the console's PyBullet world feeds the flight controller's sensors."""

    vehicle: str = Field("paper_quad", description="vehicle file of the simulated world")
    sensor_hz: float = Field(250.0, ge=50.0, le=1000.0, description="HIL_SENSOR rate")
    gps_hz: float = Field(10.0, ge=1.0, le=50.0, description="HIL_GPS rate")
    state_hz: float = Field(50.0, ge=1.0, le=500.0, description="HIL_STATE_QUATERNION rate")
    lockstep: bool = Field(True, description="wait for HIL_ACTUATOR_CONTROLS when the vehicle sets its LOCKSTEP flag")
    lockstep_timeout: float = Field(0.05, gt=0.0, le=1.0, description="s to wait for actuators before stepping anyway")
    home: tuple[float, float, float] = Field((47.397742, 8.545594, 488.0), description="lat deg, lon deg, alt m AMSL")
    motor_map: tuple[int, ...] | None = Field(None, description="controls[] index driving each rotor (vehicle order)")
    seed: int = 0


class LinkProfile(_M):
    """Everything the console needs to fly through one MAVLink link."""

    name: str = "link"
    description: str = ""
    url: str
    peer: str | None = Field(
        None, description="udpin only: the vehicle's IPv4:PORT; nobody else is heard or answered (default: the first heard)"
    )
    baud: int = Field(921600, gt=0)
    source_system: int = Field(1, ge=1, le=255)
    source_component: int = Field(191, ge=1, le=255)
    target_system: int = Field(1, ge=1, le=255)
    target_component: int = Field(1, ge=0, le=255)
    dialect: str = "common"
    mavlink: Literal[2] = 2
    signing: Signing | None = None
    rates: Rates = Rates()
    trigger: Literal["HIGHRES_IMU", "SCALED_IMU", "ATTITUDE", "LOCAL_POSITION_NED", "ODOMETRY"] = "HIGHRES_IMU"
    position: Literal["LOCAL_POSITION_NED", "ODOMETRY"] = "LOCAL_POSITION_NED"
    imu: Literal["HIGHRES_IMU", "SCALED_IMU"] = "HIGHRES_IMU"
    safety: Safety = Safety()
    offboard_warmup: float = Field(1.2, ge=1.0, le=10.0, description="s of set points before asking for offboard (PX4: > 1 s)")
    arm_timeout: float = Field(5.0, gt=0.0, le=60.0, description="s each arming step may take")
    zero_origin: bool = Field(True, description="re-zero the world origin at the vehicle's position when arming")
    test_hooks: bool = Field(False, description="allow the test vehicle's push hook (MAV_CMD_USER_1)")
    hil: HilOptions | None = None
    source: str = "<profile>"

    @field_validator("dialect")
    @classmethod
    def _dialect(cls, v: str) -> str:
        try:
            importlib.import_module(f"pymavlink.dialects.v20.{v}")
        except ImportError:
            raise ValueError(
                f"unknown MAVLink dialect {v!r} (pymavlink.dialects.v20 has common, all, ardupilotmega, ...)"
            ) from None
        return v

    @field_validator("url")
    @classmethod
    def _url(cls, v: str) -> str:
        from .link import parse_url  # noqa: PLC0415 - avoids an import cycle

        parse_url(v)
        return v

    @field_validator("peer")
    @classmethod
    def _peer(cls, v: str | None) -> str | None:
        if v is not None:
            parse_peer(v)
        return v

    @model_validator(mode="after")
    def _peer_needs_udpin(self) -> LinkProfile:
        if self.peer is not None and not self.url.lower().startswith(("udpin:", "udp:")):
            raise ValueError("peer: only a udpin link has a peer to name (udpout sends to its URL; TCP and serial have one)")
        return self

    def peer_addr(self) -> tuple[str, int] | None:
        """The configured peer as (IPv4, port), or None (the first one heard)."""
        return parse_peer(self.peer) if self.peer is not None else None

    def signing_key(self) -> bytes | None:
        """The 32-byte signing key, or None when signing is off."""
        if self.signing is None:
            return None
        return load_key(self.signing.key, self.source)

    def with_updates(self, **changes: Any) -> LinkProfile:
        """A copy with top-level keys replaced (validated)."""
        data = self.model_dump()
        data.update(changes)
        return profile_from_mapping(data, self.source)


def parse_peer(text: str) -> tuple[str, int]:
    """``IPv4:PORT`` (the address a peer's datagrams come from) as (host, port); ValueError if not."""
    host, sep, port = str(text).strip().rpartition(":")
    try:
        addr = str(ipaddress.IPv4Address(host))
    except ValueError:
        raise ValueError(f"peer {str(text)[:40]!r}: expected IPv4:PORT, e.g. 127.0.0.1:14580") from None
    if not (sep and port.isascii() and port.isdigit() and len(port) <= 5 and 1 <= int(port) <= 65535):
        raise ValueError(f"peer {str(text)[:40]!r}: the port must be 1..65535")
    return addr, int(port)


def load_key(path: str | Path, source: str = "<profile>") -> bytes:
    """Read a signing key file: 32 raw bytes, 64 hex digits, or a passphrase (SHA-256 of it)."""
    p = Path(path).expanduser()
    if not p.is_absolute() and source not in ("<profile>", "<url>"):
        p = Path(source).parent / p
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ProfileError(f"{source}: signing.key: cannot read {p} ({exc.strerror or exc})") from None
    if len(raw) == 32:
        return raw
    text = raw.decode("utf-8", errors="replace").strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    if not text:
        raise ProfileError(f"{source}: signing.key: {p} is empty")
    return hashlib.sha256(text.encode()).digest()


def _describe(exc: ValidationError) -> str:
    err = exc.errors()[0]
    loc = ".".join(str(x) for x in err["loc"]) or "(top)"
    msg = err["msg"].removeprefix("Value error, ")
    return f"{loc}: {msg}"


def profile_from_mapping(data: Any, source: str = "<profile>") -> LinkProfile:
    """Validate a parsed profile, naming ``source`` and the offending key in any error."""
    if not isinstance(data, dict):
        raise ProfileError(f"{source}: a link profile must be a mapping, got {type(data).__name__}")
    if "url" not in data:
        raise ProfileError(f"{source}: missing required key 'url'")
    try:
        return LinkProfile(**{**data, "source": source})
    except ValidationError as exc:
        raise ProfileError(f"{source}: {_describe(exc)}") from None
    except ValueError as exc:  # parse_url inside a validator
        raise ProfileError(f"{source}: {exc}") from None


def resolve_profile_path(name_or_path: str | Path) -> Path:
    p = Path(name_or_path).expanduser()
    try:
        if p.exists():
            return p
    except (OSError, ValueError):  # a name too long, a NUL byte
        raise ProfileError(f"{str(name_or_path)[:40]!r}: not a usable profile path") from None
    for cand in (HIL_DIR / f"{name_or_path}.yaml", HIL_DIR / str(name_or_path)):
        if cand.exists():
            return cand
    names = ", ".join(sorted(f.stem for f in HIL_DIR.glob("*.yaml"))) or "none"
    raise ProfileError(f"{name_or_path}: no such link profile (a file, or a name in hil/: {names})")


def load_profile(name_or_path: str | Path) -> LinkProfile:
    """Read and validate a link profile (a path, or a name in ``hil/``)."""
    path = resolve_profile_path(name_or_path)
    try:
        data = parse_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ProfileError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise ProfileError(f"{path}: not valid YAML ({exc})") from None
    return profile_from_mapping(data, str(path))


def looks_like_url(text: str) -> bool:
    """A link URL rather than a profile name/path (``udpin:...``, ``/dev/tty...``, ``COM3``)."""
    text = str(text)
    head = text.split(":", 1)[0].lower()
    if head in ("udpin", "udpout", "udp", "tcp", "tcpin", "serial") or text.startswith("/dev/"):
        return True
    if text.endswith((".yaml", ".yml")):
        return False
    dev = Path(text.split(",", 1)[0])
    try:
        return dev.exists() and not dev.is_file() and not dev.is_dir()  # a tty or pty (e.g. socat's link=)
    except (OSError, ValueError):  # a name too long, a NUL byte: not a device either
        return False


def resolve_profile(path_or_url: str | Path | LinkProfile, **overrides: Any) -> LinkProfile:
    """A profile from a file/name in hil/ or a bare URL (defaults for everything else)."""
    if isinstance(path_or_url, LinkProfile):
        prof = path_or_url
    elif looks_like_url(str(path_or_url)):
        prof = profile_from_mapping({"name": "url", "url": str(path_or_url)}, "<url>")
    else:
        prof = load_profile(path_or_url)
    return prof.with_updates(**overrides) if overrides else prof
