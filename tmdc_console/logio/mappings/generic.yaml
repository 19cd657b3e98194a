# Last resort: any topic of a standard type (sorted by name, the first one wins).
name: generic
roles:
  pose:
    - {topic: "*", type: nav_msgs/msg/Odometry}
    - {topic: "*", type: geometry_msgs/msg/PoseStamped}
    - {topic: "*", type: geometry_msgs/msg/PoseWithCovarianceStamped}
    - {topic: "*", type: geometry_msgs/msg/TransformStamped}
  velocity:
    - {topic: "*", type: geometry_msgs/msg/TwistStamped}
  imu:
    - {topic: "*", type: sensor_msgs/msg/Imu}
  attitude_setpoint:
    - {topic: "*", type: mavros_msgs/msg/AttitudeTarget, scale: 100}
  position_setpoint:
    - {topic: "*", type: mavros_msgs/msg/PositionTarget}
  rc:
    - {topic: "*", type: mavros_msgs/msg/RCIn}
  motors:
    - {topic: "*", type: mavros_msgs/msg/RCOut}
  state:
    - {topic: "*", type: mavros_msgs/msg/State}
  landed:
    - {topic: "*", type: mavros_msgs/msg/ExtendedState}
