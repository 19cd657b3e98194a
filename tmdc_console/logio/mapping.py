"""Which topic fills which role, and how its messages are read: topic detection + mapping files.

A mapping file (YAML) lists, per role, candidate topics in order of preference::

    name: my_rig
    roles:
      pose:                                   # role (see model.ROLE_SIGNALS)
        - topic: /vrpn_client_node/*/pose     # exact name or a glob
          type: geometry_msgs/msg/PoseStamped # optional: only a topic of this type
          world: enu                          # enu | ned | yup   (source world axes)
          body: flu                           # flu | frd | yup   (source body axes)
      thrust:
        - topic: /my/thrust
          fields: {thrust: data}              # signal -> dotted field path, for any type
          scale: 100                          # multiply (here 0..1 -> %)
          stamp: log                          # header (default if the type has one) | log | a field path
          stamp_unit: us                      # for a stamp field: s | ms | us | ns

Other keys: ``velocity_frame: world | body`` (an Odometry's twist; REP-105 says body),
``quat_order: wxyz | xyzw`` (for quaternions stored as arrays); for ``motors``:
``range: [min, max]`` (the output that means stopped and full: PWM us, or ``[0, 1]`` for
normalised outputs; without it a ULog's PWM_MAIN_MIN/PWM_MAIN_MAX or PWM_MIN/PWM_MAX parameters,
else 1000-2000 us, noted) and ``motors: N`` (how many of the outputs are motors, default 4); for
``position_setpoint``: ``feedforward: false`` when the topic's velocity is a position loop's
output (PX4's vehicle_local_position_setpoint), used only on axes without a position. A user mapping is tried before
the shipped ones (``mappings/*.yaml``: tmdc, mavros, px4, dji, vrpn, generic); its topics must
exist in the file. Known message types need no ``fields``.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..datafiles import parse_yaml
from .errors import LogError
from .frames import BODY_FRAMES, WORLD_FRAMES
from .model import ROLE_SIGNALS

MAPPING_DIR = Path(__file__).resolve().parent / "mappings"
#: shipped mappings in the order they are tried
SHIPPED = ("tmdc", "mavros", "px4", "dji", "vrpn", "generic")

#: Known message types: signal -> dotted field path. A role takes the signals it needs.
TYPE_FIELDS: dict[str, dict[str, str]] = {
    "geometry_msgs/msg/PoseStamped": {"p": "pose.position", "quat": "pose.orientation"},
    "geometry_msgs/msg/PoseWithCovarianceStamped": {"p": "pose.pose.position", "quat": "pose.pose.orientation"},
    "geometry_msgs/msg/TransformStamped": {"p": "transform.translation", "quat": "transform.rotation"},
    "geometry_msgs/msg/PointStamped": {"p": "point"},
    "geometry_msgs/msg/QuaternionStamped": {"quat": "quaternion"},
    "geometry_msgs/msg/TwistStamped": {"v": "twist.linear"},
    "geometry_msgs/msg/TwistWithCovarianceStamped": {"v": "twist.twist.linear"},
    "geometry_msgs/msg/Vector3Stamped": {"v": "vector"},
    "nav_msgs/msg/Odometry": {"p": "pose.pose.position", "quat": "pose.pose.orientation", "v": "twist.twist.linear"},
    "sensor_msgs/msg/Imu": {"accel": "linear_acceleration", "gyro": "angular_velocity", "quat": "orientation"},
    "sensor_msgs/msg/Joy": {"channels": "axes"},
    "mavros_msgs/msg/AttitudeTarget": {
        "thrust": "thrust",
        "quat": "orientation",
        "body_rate": "body_rate",
        "type_mask": "type_mask",
    },
    "mavros_msgs/msg/PositionTarget": {"p": "position", "v": "velocity", "yaw": "yaw", "type_mask": "type_mask"},
    "mavros_msgs/msg/RCIn": {"channels": "channels"},
    "mavros_msgs/msg/RCOut": {"outputs": "channels"},
    "mavros_msgs/msg/State": {"armed": "armed", "mode": "mode"},
    "mavros_msgs/msg/ExtendedState": {"landed_state": "landed_state"},
    "std_msgs/msg/Float32": {"thrust": "data"},
    "std_msgs/msg/Float64": {"thrust": "data"},
    "tmdc_msgs/msg/Command": {"thrust": "thrust"},
    "tmdc_msgs/msg/Event": {"kind": "kind", "params": "params_json"},
}
#: Types without a header stamp (their bag time is used).
#: mavros stamps its state and RC messages with its own receive time: the bag time is as good.
NO_HEADER = {
    "std_msgs/msg/Float32",
    "std_msgs/msg/Float64",
    "mavros_msgs/msg/State",
    "mavros_msgs/msg/ExtendedState",
    "mavros_msgs/msg/RCIn",
    "mavros_msgs/msg/RCOut",
}
_SPEC_KEYS = {
    "topic",
    "type",
    "world",
    "body",
    "fields",
    "scale",
    "stamp",
    "stamp_unit",
    "velocity_frame",
    "quat_order",
    "range",
    "motors",
    "feedforward",
}
DEFAULT_MOTORS = 4  # outputs read as motors when a mapping does not say
_UNITS = {"s": 1e9, "ms": 1e6, "us": 1e3, "ns": 1.0}


@dataclass(frozen=True)
class RoleSpec:
    """One candidate for a role: a topic pattern and how to read it (see the module docstring)."""

    role: str
    topic: str
    type: str | None = None
    world: str = "enu"
    body: str = "flu"
    fields: dict[str, str] | None = None
    scale: float = 1.0
    stamp: str = "header"
    stamp_unit: str = "ns"
    velocity_frame: str = "world"
    quat_order: str = "wxyz"
    range: tuple[float, float] | None = None  # motors: output at stop and at full (None: PWM, from the log)
    motors: int = DEFAULT_MOTORS
    feedforward: bool = True  # position_setpoint: its velocity is a feed-forward (False: only where no position is set)
    source: str = ""  # the mapping file it came from

    def matches(self, topic: str, msgtype: str) -> bool:
        return fnmatch.fnmatchcase(topic, self.topic) and (self.type is None or self.type == msgtype)

    def field_paths(self, msgtype: str) -> dict[str, str] | None:
        """The signal -> field path table for ``msgtype`` in this role, or None if it cannot be read."""
        table = self.fields if self.fields is not None else TYPE_FIELDS.get(msgtype)
        if table is None:
            return None
        wanted = set(ROLE_SIGNALS[self.role]) | {"type_mask"}
        paths = {s: p for s, p in table.items() if s in wanted}
        return paths or None

    def stamp_scale(self) -> float:
        return _UNITS[self.stamp_unit]


@dataclass
class Mapping:
    """A mapping file: name, source path and per-role candidates in order of preference."""

    name: str
    source: str
    roles: dict[str, list[RoleSpec]] = field(default_factory=dict)


def _spec(role: str, raw: Any, where: str) -> RoleSpec:
    if isinstance(raw, str):
        raw = {"topic": raw}
    if not isinstance(raw, dict) or "topic" not in raw:
        raise LogError(where, f"roles.{role}: each entry needs a 'topic' (got {raw!r})")
    bad = set(raw) - _SPEC_KEYS
    if bad:
        raise LogError(where, f"roles.{role}: unknown key(s) {', '.join(sorted(bad))}; allowed: {', '.join(sorted(_SPEC_KEYS))}")
    checks = (
        ("world", WORLD_FRAMES),
        ("body", BODY_FRAMES),
        ("stamp_unit", _UNITS),
        ("velocity_frame", ("world", "body")),
        ("quat_order", ("wxyz", "xyzw")),
    )
    for key, allowed in checks:
        if key in raw and raw[key] not in allowed:
            raise LogError(where, f"roles.{role}.{key}: {raw[key]!r} is not one of {', '.join(allowed)}")
    fields = raw.get("fields")
    if fields is not None and (not isinstance(fields, dict) or not all(isinstance(v, str) for v in fields.values())):
        raise LogError(where, f"roles.{role}.fields: expected a mapping signal -> field path, got {fields!r}")
    if fields is not None:
        unknown = set(fields) - set(ROLE_SIGNALS[role])
        if unknown:
            raise LogError(
                where,
                f"roles.{role}.fields: unknown signal(s) {', '.join(sorted(unknown))}; {role} has {', '.join(ROLE_SIGNALS[role])}",
            )
    try:
        scale = float(raw.get("scale", 1.0))
    except (TypeError, ValueError):
        raise LogError(where, f"roles.{role}.scale: expected a number, got {raw.get('scale')!r}") from None
    rng = raw.get("range")
    if rng is not None:
        try:
            lo, hi = (float(x) for x in rng)
        except (TypeError, ValueError):
            raise LogError(where, f"roles.{role}.range: expected [min, max], got {rng!r}") from None
        if not hi > lo:
            raise LogError(where, f"roles.{role}.range: max must be above min, got {rng!r}")
        rng = (lo, hi)
    motors = raw.get("motors", DEFAULT_MOTORS)
    if not isinstance(motors, int) or isinstance(motors, bool) or not 1 <= motors <= 16:
        raise LogError(where, f"roles.{role}.motors: expected a number of motors 1-16, got {motors!r}")
    return RoleSpec(
        role=role,
        topic=str(raw["topic"]),
        type=raw.get("type"),
        world=raw.get("world", "enu"),
        body=raw.get("body", "flu"),
        fields=dict(fields) if fields is not None else None,
        scale=scale,
        stamp=str(raw.get("stamp", "header")),
        stamp_unit=raw.get("stamp_unit", "ns"),
        velocity_frame=raw.get("velocity_frame", "world"),
        quat_order=raw.get("quat_order", "wxyz"),
        range=rng,
        motors=motors,
        feedforward=bool(raw.get("feedforward", True)),
        source=where,
    )


def mapping_from_dict(data: Any, source: str = "<mapping>") -> Mapping:
    """Validate a parsed mapping file; errors name ``source`` and the key."""
    if not isinstance(data, dict) or not isinstance(data.get("roles"), dict):
        raise LogError(source, "a mapping file needs a 'roles:' mapping (role -> list of topics)")
    roles: dict[str, list[RoleSpec]] = {}
    for role, entries in data["roles"].items():
        if role not in ROLE_SIGNALS:
            raise LogError(source, f"roles.{role}: unknown role; roles are {', '.join(ROLE_SIGNALS)}")
        entries = entries if isinstance(entries, list) else [entries]
        roles[role] = [_spec(role, e, source) for e in entries]
    return Mapping(str(data.get("name", Path(source).stem)), source, roles)


def load_mapping(path: Path | str) -> Mapping:
    """Read a mapping file (YAML, see the module docstring)."""
    path = Path(path)
    try:
        data = parse_yaml(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise LogError(path, f"cannot read mapping file ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise LogError(path, f"mapping file is not valid YAML ({exc})") from None
    return mapping_from_dict(data, str(path))


_shipped_cache: list[Mapping] | None = None


def shipped_mappings() -> list[Mapping]:
    """The mappings shipped in ``mappings/``, in the order they are tried."""
    global _shipped_cache
    if _shipped_cache is None:
        _shipped_cache = [load_mapping(MAPPING_DIR / f"{name}.yaml") for name in SHIPPED]
    return _shipped_cache


@dataclass
class Assignment:
    """The topic chosen for a role and the spec to read it with."""

    role: str
    topic: str
    msgtype: str
    spec: RoleSpec
    paths: dict[str, str]


def assign_roles(
    path: Path, topics: dict[str, str], user: Mapping | None = None, known_types: set[str] | None = None
) -> tuple[dict[str, Assignment], list[str]]:
    """Pick one topic per role. ``topics``: topic -> msgtype in the file. ``known_types``: types
    that can be decoded (None: all). Returns the assignments and notes (what was skipped, why).

    A role named in the user's mapping must be found, or :class:`LogError` names the topic.
    """
    notes: list[str] = []
    chosen: dict[str, Assignment] = {}
    mappings = ([user] if user else []) + shipped_mappings()
    for role in ROLE_SIGNALS:
        for m in mappings:
            for spec in m.roles.get(role, []):
                hits = sorted(t for t, ty in topics.items() if spec.matches(t, ty))
                for topic in hits:
                    msgtype = topics[topic]
                    paths = spec.field_paths(msgtype)
                    if paths is None:
                        notes.append(
                            f"{role}: {topic} has type {msgtype}, which this role cannot read (add 'fields:' in a mapping)"
                        )
                        continue
                    if known_types is not None and msgtype not in known_types:
                        notes.append(f"{role}: {topic} skipped, no definition of {msgtype} in the file")
                        continue
                    chosen[role] = Assignment(role, topic, msgtype, spec, paths)
                    break
                if role in chosen:
                    break
            if role in chosen:
                break
            if m is user and role in user.roles:
                wanted = ", ".join(s.topic for s in user.roles[role])
                raise LogError(
                    path, f"mapping {user.source} asks for {role} from {wanted}, which the file does not have (or cannot decode)"
                )
    return chosen, notes
