"""Message definitions of common autopilot packages, for bags that do not embed their own.

rosbags decodes every type whose definition the file carries (MCAP schemas, ROS 1 connection
records, rosbag2's ``message_definitions`` table). Older rosbag2 files carry none; for those the
importer falls back to ROS 2 Humble's standard types plus these (and says so in the log's
notes). Texts follow mavros_msgs 1.x/2.x and px4_msgs (PX4 1.14).
"""

from __future__ import annotations

from functools import cache

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

MAVROS: dict[str, str] = {
    "mavros_msgs/msg/AttitudeTarget": """\
std_msgs/Header header
uint8 type_mask
uint8 IGNORE_ROLL_RATE=1
uint8 IGNORE_PITCH_RATE=2
uint8 IGNORE_YAW_RATE=4
uint8 IGNORE_THRUST=64
uint8 IGNORE_ATTITUDE=128
geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 body_rate
float32 thrust
""",
    "mavros_msgs/msg/PositionTarget": """\
std_msgs/Header header
uint8 coordinate_frame
uint8 FRAME_LOCAL_NED=1
uint8 FRAME_LOCAL_OFFSET_NED=7
uint8 FRAME_BODY_NED=8
uint8 FRAME_BODY_OFFSET_NED=9
uint16 type_mask
uint16 IGNORE_PX=1
uint16 IGNORE_PY=2
uint16 IGNORE_PZ=4
uint16 IGNORE_VX=8
uint16 IGNORE_VY=16
uint16 IGNORE_VZ=32
uint16 IGNORE_AFX=64
uint16 IGNORE_AFY=128
uint16 IGNORE_AFZ=256
uint16 FORCE=512
uint16 IGNORE_YAW=1024
uint16 IGNORE_YAW_RATE=2048
geometry_msgs/Point position
geometry_msgs/Vector3 velocity
geometry_msgs/Vector3 acceleration_or_force
float32 yaw
float32 yaw_rate
""",
    "mavros_msgs/msg/RCIn": """\
std_msgs/Header header
uint8 rssi
uint16[] channels
""",
    "mavros_msgs/msg/State": """\
std_msgs/Header header
bool connected
bool armed
bool guided
bool manual_input
string mode
uint8 system_status
""",
}

PX4: dict[str, str] = {
    "px4_msgs/msg/VehicleOdometry": """\
uint64 timestamp
uint64 timestamp_sample
uint8 POSE_FRAME_UNKNOWN=0
uint8 POSE_FRAME_NED=1
uint8 POSE_FRAME_FRD=2
uint8 pose_frame
float32[3] position
float32[4] q
uint8 VELOCITY_FRAME_UNKNOWN=0
uint8 VELOCITY_FRAME_NED=1
uint8 VELOCITY_FRAME_FRD=2
uint8 VELOCITY_FRAME_BODY_FRD=3
uint8 velocity_frame
float32[3] velocity
float32[3] angular_velocity
float32[3] position_variance
float32[3] orientation_variance
float32[3] velocity_variance
uint8 reset_counter
int8 quality
""",
    "px4_msgs/msg/SensorCombined": """\
uint64 timestamp
float32[3] gyro_rad
uint32 gyro_integral_dt
int32 accelerometer_timestamp_relative
float32[3] accelerometer_m_s2
uint32 accelerometer_integral_dt
uint8 accelerometer_clipping
uint8 gyro_clipping
uint8 accel_calibration_count
uint8 gyro_calibration_count
""",
    "px4_msgs/msg/VehicleAttitudeSetpoint": """\
uint64 timestamp
float32 roll_body
float32 pitch_body
float32 yaw_body
float32 yaw_sp_move_rate
float32[4] q_d
float32[3] thrust_body
bool reset_integral
bool fw_control_yaw_wheel
""",
    "px4_msgs/msg/TrajectorySetpoint": """\
uint64 timestamp
float32[3] position
float32[3] velocity
float32[3] acceleration
float32[3] jerk
float32 yaw
float32 yawspeed
""",
}


def register_all(ts: Typestore) -> Typestore:
    """Add the mavros_msgs and px4_msgs definitions above to ``ts`` (in place) and return it."""
    types: dict = {}
    for name, text in {**MAVROS, **PX4}.items():
        types.update(get_types_from_msg(text, name))
    ts.register(types)
    return ts


@cache
def fallback_typestore(ros1: bool = False) -> Typestore:
    """ROS 2 Humble (or ROS 1 Noetic) standard types plus mavros_msgs and px4_msgs."""
    return register_all(get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE))
