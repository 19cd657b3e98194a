# PX4 over uXRCE-DDS (ROS 2, px4_msgs): NED world, FRD body, stamps in microseconds since boot.
name: px4
roles:
  pose:
    - {topic: /fmu/out/vehicle_odometry, world: ned, body: frd, fields: {p: position, quat: q, v: velocity}, stamp: timestamp, stamp_unit: us}
  imu:
    - {topic: /fmu/out/sensor_combined, body: frd, fields: {gyro: gyro_rad, accel: accelerometer_m_s2}, stamp: timestamp, stamp_unit: us}
  attitude_setpoint:
    # thrust_body is the normalised thrust vector in FRD: up is -z, hence scale -100 (-> %)
    - {topic: /fmu/out/vehicle_attitude_setpoint, world: ned, body: frd, fields: {thrust: "thrust_body[2]", quat: q_d}, scale: -100, stamp: timestamp, stamp_unit: us}
    - {topic: /fmu/in/vehicle_attitude_setpoint, world: ned, body: frd, fields: {thrust: "thrust_body[2]", quat: q_d}, scale: -100, stamp: timestamp, stamp_unit: us}
  thrust:
    - {topic: "/fmu/*/vehicle_thrust_setpoint", fields: {thrust: "xyz[2]"}, scale: -100, stamp: timestamp, stamp_unit: us}
  position_setpoint:
    - {topic: /fmu/in/trajectory_setpoint, world: ned, fields: {p: position, v: velocity, yaw: yaw}, stamp: timestamp, stamp_unit: us}
  motors:
    - {topic: "/fmu/*/actuator_motors", fields: {outputs: control}, range: [0, 1], stamp: timestamp, stamp_unit: us}
    - {topic: "/fmu/out/actuator_outputs", fields: {outputs: output}, stamp: timestamp, stamp_unit: us}
  state:
    - {topic: "/fmu/out/vehicle_status*", fields: {arming_state: arming_state}, stamp: timestamp, stamp_unit: us}
  landed:
    - {topic: /fmu/out/vehicle_land_detected, fields: {landed: landed}, stamp: timestamp, stamp_unit: us}
