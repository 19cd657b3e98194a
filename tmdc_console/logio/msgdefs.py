"""Message definitions of common autopilot packages, for bags that do not embed their own.

rosbags decodes every type whose definition the file carries (MCAP schemas, ROS 1 connection
records, rosbag2's ``message_definitions`` table). Older rosbag2 files carry none; for those the
importer falls back to ROS 2 Humble's standard types plus these (and says so in the log's
notes). Field layouts follow mavros_msgs 1.x/2.x and px4_msgs (PX4 1.14; VehicleStatus as in
PX4's main branch of 2025, whose layout changes between releases: a bag that embeds its own
definition is read with that one). Only the types the importer reads are here; constants are
kept where the reader interprets the values (type masks, arming and landed states).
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
    "mavros_msgs/msg/RCOut": """\
std_msgs/Header header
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
    "mavros_msgs/msg/ExtendedState": """\
uint8 VTOL_STATE_UNDEFINED=0
uint8 VTOL_STATE_TRANSITION_TO_FW=1
uint8 VTOL_STATE_TRANSITION_TO_MC=2
uint8 VTOL_STATE_MC=3
uint8 VTOL_STATE_FW=4
uint8 LANDED_STATE_UNDEFINED=0
uint8 LANDED_STATE_ON_GROUND=1
uint8 LANDED_STATE_IN_AIR=2
uint8 LANDED_STATE_TAKEOFF=3
uint8 LANDED_STATE_LANDING=4
std_msgs/Header header
uint8 vtol_state
uint8 landed_state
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
    "px4_msgs/msg/VehicleThrustSetpoint": """\
uint64 timestamp
uint64 timestamp_sample
float32[3] xyz
""",
    "px4_msgs/msg/ActuatorMotors": """\
uint64 timestamp
uint64 timestamp_sample
uint16 reversible_flags
uint8 ACTUATOR_FUNCTION_MOTOR1=101
uint8 NUM_CONTROLS=12
float32[12] control
""",
    "px4_msgs/msg/ActuatorOutputs": """\
uint64 timestamp
uint8 NUM_ACTUATOR_OUTPUTS=16
uint32 noutputs
float32[16] output
""",
    "px4_msgs/msg/VehicleLandDetected": """\
uint64 timestamp
bool freefall
bool ground_contact
bool maybe_landed
bool landed
bool in_ground_effect
bool in_descend
bool has_low_throttle
bool vertical_movement
bool horizontal_movement
bool close_to_ground_or_skipped_check
bool at_rest
""",
    "px4_msgs/msg/VehicleStatus": """\
uint64 timestamp
uint64 armed_time
uint64 takeoff_time
uint8 arming_state
uint8 ARMING_STATE_DISARMED=1
uint8 ARMING_STATE_ARMED=2
uint8 latest_arming_reason
uint8 latest_disarming_reason
uint64 nav_state_timestamp
uint8 nav_state_user_intention
uint8 nav_state
uint8 executor_in_charge
uint32 valid_nav_states_mask
uint32 can_set_nav_states_mask
uint16 failure_detector_status
uint8 hil_state
uint8 vehicle_type
bool failsafe
bool failsafe_and_user_took_over
uint8 failsafe_defer_state
bool emergency_declared
bool gcs_connection_lost
uint8 gcs_connection_lost_counter
bool high_latency_data_link_lost
bool is_vtol
bool is_vtol_tailsitter
bool in_transition_mode
bool in_transition_to_fw
uint8 system_type
uint8 system_id
uint8 component_id
bool safety_button_available
bool safety_off
bool power_input_valid
bool usb_connected
bool open_drone_id_system_present
bool open_drone_id_system_healthy
bool parachute_system_present
bool parachute_system_healthy
bool avoidance_system_required
bool avoidance_system_valid
bool rc_calibration_in_progress
bool calibration_enabled
bool pre_flight_checks_pass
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
