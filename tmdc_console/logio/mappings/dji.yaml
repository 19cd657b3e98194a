# DJI Onboard SDK ROS (dji_sdk 3.x and dji_osdk_ros 4.x): ENU ground frame, FLU body
# (the SDK's attitude is FLU body -> ENU ground), local position relative to the set origin.
name: dji
roles:
  pose:
    - {topic: /dji_sdk/local_position, type: geometry_msgs/msg/PointStamped}
    - {topic: /dji_osdk_ros/local_position, type: geometry_msgs/msg/PointStamped}
  attitude:
    - {topic: /dji_sdk/attitude, type: geometry_msgs/msg/QuaternionStamped}
    - {topic: /dji_osdk_ros/attitude, type: geometry_msgs/msg/QuaternionStamped}
  velocity:
    - {topic: /dji_sdk/velocity, type: geometry_msgs/msg/Vector3Stamped}
    - {topic: /dji_osdk_ros/velocity, type: geometry_msgs/msg/Vector3Stamped}
  imu:
    - /dji_sdk/imu
    - /dji_osdk_ros/imu
  rc:
    - /dji_sdk/rc
    - /dji_osdk_ros/rc
