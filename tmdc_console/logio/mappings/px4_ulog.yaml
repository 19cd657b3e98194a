# PX4 ULog (.ulg): topic = uORB message name; fields are ULog field names ("q" means q[0..3],
# "x,y,z" three scalar fields, "thrust_body[2]" one element). NED world, FRD body, stamps in us.
name: px4_ulog
roles:
  pose:
    - {topic: vehicle_local_position, world: ned, fields: {p: "x,y,z", v: "vx,vy,vz"}}
  attitude:
    - {topic: vehicle_attitude, world: ned, body: frd, fields: {quat: q}}
  imu:
    - {topic: sensor_combined, body: frd, fields: {gyro: gyro_rad, accel: accelerometer_m_s2}}
  attitude_setpoint:
    - {topic: vehicle_attitude_setpoint, world: ned, body: frd, fields: {thrust: "thrust_body[2]", quat: q_d}, scale: -100}
    - {topic: vehicle_attitude_setpoint, world: ned, body: frd, fields: {thrust: thrust, quat: q_d}, scale: 100}
  position_setpoint:
    - {topic: trajectory_setpoint, world: ned, fields: {p: position, v: velocity, yaw: yaw}}
    - {topic: trajectory_setpoint, world: ned, fields: {p: "x,y,z", v: "vx,vy,vz", yaw: yaw}}
    - {topic: vehicle_local_position_setpoint, world: ned, fields: {p: "x,y,z", v: "vx,vy,vz", yaw: yaw}}
  rc:
    - {topic: input_rc, fields: {channels: values}}
