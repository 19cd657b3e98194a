# MAVROS (ROS 1 and ROS 2). mavros converts to ROS frames itself: world ENU ("map"), body FLU
# ("base_link"); thrust in AttitudeTarget is normalised 0..1, hence scale 100 (-> %).
name: mavros
roles:
  pose:
    - /mavros/local_position/pose
    - {topic: /mavros/local_position/odom, velocity_frame: body}   # REP-105: twist in base_link
    - /mavros/vision_pose/pose
    - /mavros/mocap/pose
  velocity:
    - /mavros/local_position/velocity_local
  imu:
    - /mavros/imu/data
    - /mavros/imu/data_raw
  attitude_setpoint:
    - {topic: /mavros/setpoint_raw/attitude, scale: 100}          # what the companion commanded
    - {topic: /mavros/setpoint_raw/target_attitude, scale: 100}   # what the autopilot reports it flies
  position_setpoint:
    - /mavros/setpoint_raw/local
    - /mavros/setpoint_position/local
    - /mavros/setpoint_raw/target_local
  rc:
    - /mavros/rc/in
  motors:
    - /mavros/rc/out          # the autopilot's servo outputs, PWM us (range from a mapping file)
  state:
    - /mavros/state
  landed:
    - /mavros/extended_state  # landed_state: the autopilot's land detector
