# The console's own recordings (tmdc_console.recording): world ENU, body FLU already.
name: tmdc
roles:
  pose:
    - {topic: /estimate/odom, type: nav_msgs/msg/Odometry, velocity_frame: world}  # not REP-105: world twist
  imu:
    - {topic: /imu, type: sensor_msgs/msg/Imu}
  thrust:
    - {topic: /tmdc/command, type: tmdc_msgs/msg/Command}                        # already in %
  position_setpoint:
    - {topic: /setpoint/pose, type: geometry_msgs/msg/PoseStamped}
  velocity_setpoint:
    - {topic: /setpoint/twist, type: geometry_msgs/msg/TwistStamped}
  setpoint_modes:
    - {topic: /setpoint/modes, type: tmdc_msgs/msg/AxisModes, fields: {mode_x: x, mode_y: y, mode_z: z}}
  events:
    - {topic: /tmdc/events, type: tmdc_msgs/msg/Event}
