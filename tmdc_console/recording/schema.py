"""The recording format: project message types (package ``tmdc_msgs``) and the topic table.

A recording is a ROS 2 bag (rosbag2 folder with ``metadata.yaml`` + one MCAP file, CDR
encoding). Standard topics use stock ROS 2 Humble types so PlotJuggler and Foxglove show them
natively; the few project types below are embedded in the MCAP schema records, so any reader
(rosbags ``AnyReader``, Foxglove, PlotJuggler, ``ros2 bag``) decodes them without a ROS install.

Frames and units are the project's: world ``world`` FLU/ENU (z up), body ``base_link`` FLU,
SI units, thrust in % of the vehicle's maximum total thrust, time stamps = plant time.
"""

from __future__ import annotations

from typing import NamedTuple

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from ..core.types import AxisMode

PACKAGE = "tmdc_msgs"

#: Code of each mode in ``tmdc_msgs/msg/AxisModes`` x, y, z (numbers, so plot tools can graph them).
AXIS_MODE_CODES: tuple[AxisMode, ...] = (AxisMode.POSITION, AxisMode.VELOCITY)

#: ``tmdc_msgs`` definitions (.msg text). Changing a definition changes its RIHS01 hash, and
#: old recordings keep decoding because each bag embeds the definitions it was written with.
MSG_DEFINITIONS: dict[str, str] = {
    f"{PACKAGE}/msg/Rotors": """\
# Ground truth of the rotors and the vehicle's mass.
std_msgs/Header header
float64[] thrust      # N, one per rotor, in the plant's rotor order
float64 mass          # kg, total including payloads
string contact        # what the vehicle touches ("" = nothing, e.g. "ground")
""",
    f"{PACKAGE}/msg/EstimateExtra": """\
# Estimate fields that nav_msgs/Odometry has no place for.
std_msgs/Header header
bool on_ground        # the land detector says the vehicle rests on the ground
""",
    f"{PACKAGE}/msg/AxisModes": """\
# How each translational axis (x, y, z) is commanded.
uint8 POSITION=0
uint8 VELOCITY=1
std_msgs/Header header
uint8 x               # POSITION (p* tracked) or VELOCITY (v* given); scalars, not uint8[3],
uint8 y               # because several tools show uint8 arrays as binary blobs, not plots
uint8 z
float64 yaw           # rad, world: heading set point (also in /setpoint/pose as a quaternion)
""",
    f"{PACKAGE}/msg/Command": """\
# The controller's attitude-interface command (what SET_ATTITUDE_TARGET carries).
std_msgs/Header header
float64 thrust        # % of max total thrust, linear in force
float64 roll          # rad, ZYX Euler, FLU
float64 pitch         # rad, ZYX Euler, FLU
float64 yaw_rate      # rad/s about body z (FLU)
string preset         # controller preset that produced it (e.g. "tmdc")
""",
    f"{PACKAGE}/msg/Diagnostics": """\
# Controller internals of one update; held values are those of the last tick.
std_msgs/Header header
float64[3] v_sp       # m/s, world: velocity set point v*
float64[3] a_sp       # m/s^2, world (x/y in the heading frame under DMC): a* = q
float64[3] e_a        # m/s^2: acceleration error
float64 d_gamma       # %: last microstep / thrust change
float64 gamma         # %: accumulated thrust f_z
string[] ticked       # loops that ticked in this update (sorted)
""",
    f"{PACKAGE}/msg/Event": """\
# Something that happened: a disturbance, a preset switch, a take-off, a fault.
std_msgs/Header header
string kind
string params_json    # JSON object with the event's parameters
""",
    f"{PACKAGE}/msg/GainSet": """\
# The complete gain set in force from this stamp on (written at start and on every change).
std_msgs/Header header
string preset
string[] names        # numeric gains, dotted keys ("tmaf.alpha_z")
float64[] values      # same order as names, in each gain's declared unit
string[] switch_names # on/off options ("options.d_on_measurement")
bool[] switch_values
""",
}


class TopicInfo(NamedTuple):
    """One row of the topic table."""

    msgtype: str
    description: str


#: rcl_interfaces/msg/Log level of an event's line on /rosout
LOG_INFO = 20
#: the logger name of the events' lines on /rosout
EVENTS_LOGGER = "tmdc.events"

#: Every topic a recording may contain: name -> (msgtype, description). Time stamps (bag and
#: header) are plant time in ns; frame ids are "world" and "base_link".
TOPICS: dict[str, TopicInfo] = {
    "/tmdc/run_info": TopicInfo(
        "std_msgs/msg/String", "Provenance as JSON (version, git commit, vehicle, scenario, gains, seed, ...); once, first stamp."
    ),
    "/truth/odom": TopicInfo(
        "nav_msgs/msg/Odometry",
        "Ground truth: pose in world; twist.linear = velocity in WORLD (deviates from REP-105, which has it in "
        "child_frame_id), twist.angular = body rates (FLU). Covariances zero.",
    ),
    "/truth/accel": TopicInfo(
        "geometry_msgs/msg/AccelStamped", "Ground truth linear acceleration, gravity removed (m/s^2, world)."
    ),
    "/truth/rotors": TopicInfo(f"{PACKAGE}/msg/Rotors", "Ground truth per-rotor thrust (N), total mass (kg), contact."),
    "/estimate/odom": TopicInfo(
        "nav_msgs/msg/Odometry",
        "State estimate the controller saw: pose (quaternion from roll/pitch/yaw ZYX); twist.linear = velocity in "
        "WORLD (not REP-105), twist.angular = body rates. Covariances zero.",
    ),
    "/estimate/accel": TopicInfo(
        "geometry_msgs/msg/AccelStamped", "Estimated linear acceleration, gravity removed (m/s^2, world, IMU rate)."
    ),
    "/estimate/extra": TopicInfo(f"{PACKAGE}/msg/EstimateExtra", "Estimate's on_ground flag (land detector)."),
    "/imu": TopicInfo(
        "sensor_msgs/msg/Imu",
        "IMU in base_link: linear_acceleration = specific force incl. gravity (reads +9.81 z at rest), "
        "angular_velocity rad/s; orientation_covariance[0] = -1 (no orientation).",
    ),
    "/setpoint/pose": TopicInfo(
        "geometry_msgs/msg/PoseStamped", "Position set point p* (m, world) and heading yaw* as a quaternion."
    ),
    "/setpoint/twist": TopicInfo(
        "geometry_msgs/msg/TwistStamped", "Velocity set point / feed-forward v* (m/s, world); angular zero."
    ),
    "/setpoint/modes": TopicInfo(f"{PACKAGE}/msg/AxisModes", "Per-axis mode (0 = position, 1 = velocity) and yaw* (rad)."),
    "/tmdc/command": TopicInfo(f"{PACKAGE}/msg/Command", "Controller output: thrust %, roll/pitch rad, yaw_rate rad/s, preset."),
    "/tmdc/diagnostics": TopicInfo(
        f"{PACKAGE}/msg/Diagnostics", "Controller internals: v*, a*, e_a, dGamma, Gamma, ticked loops."
    ),
    "/tmdc/events": TopicInfo(f"{PACKAGE}/msg/Event", "Events (kind + JSON parameters)."),
    "/rosout": TopicInfo(
        "rcl_interfaces/msg/Log",
        'Each event again as a log line for log panels (Foxglove\'s Log, rqt_console): level INFO, name "tmdc.events", '
        "msg = kind and JSON parameters; stamp as the event's.",
    ),
    "/tmdc/gains": TopicInfo(f"{PACKAGE}/msg/GainSet", "Full gain set and preset; at start and on every change."),
    # topics added later come last: the channel ids of the ones above stay what they were
    "/tf": TopicInfo(
        "tf2_msgs/msg/TFMessage",
        "The vehicle's transform world -> base_link, one per pose sample: the ground truth where the run has one "
        "(simulator, HIL world; with each /truth/odom), else the estimate (a vehicle on a link; with each /estimate/odom).",
    ),
    "/tmdc/model": TopicInfo(
        "visualization_msgs/msg/MarkerArray",
        "The vehicle drawn from its vehicle file for 3D panels: frame, rotor discs, gripper (m, in base_link, "
        "frame_locked); once, at the run's start.",
    ),
}

#: Topics whose last message holds until the next (a state, not a stream of samples): the live
#: stream sends a new subscriber the current one (ROS 2 would offer them "transient local").
LATCHED = frozenset({"/tmdc/run_info", "/tmdc/gains", "/tmdc/model"})


def make_typestore() -> Typestore:
    """A fresh ROS 2 Humble typestore with the ``tmdc_msgs`` types registered."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, text in MSG_DEFINITIONS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


class MessageSchema(NamedTuple):
    """A message type's schema as an MCAP schema record and a Foxglove channel carry it."""

    encoding: str  # "ros2msg" (or "ros2idl" for a type rosbags only knows as IDL)
    text: str  # the definition with its dependencies, as ``ros2 bag`` writes it


def message_schema(store: Typestore, msgtype: str) -> MessageSchema:
    """The schema of ``msgtype`` in ``store`` (a recording's and the live stream's alike)."""
    msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
    return MessageSchema("ros2idl" if msgdef.startswith("=" * 80 + "\nIDL: ") else "ros2msg", msgdef)


def topics_markdown() -> str:
    """The topic table as Markdown (for the recording format in ``docs/simulation.md`` and ``--help`` texts)."""
    rows = ["| topic | type | content |", "|---|---|---|"]
    rows += [f"| `{name}` | `{info.msgtype}` | {info.description} |" for name, info in TOPICS.items()]
    return "\n".join(rows)
