# PX4 ULog (.ulg): topic = uORB message name; fields are ULog field names ("q" means q[0..3],
# "x,y,z" three scalar fields, "thrust_body[2]" one element). NED world, FRD body, stamps in us.
# Every thrust source PX4 logs, in order of preference: the attitude set point's collective
# thrust, the thrust set point, the mixer input, the motors' outputs.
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
  thrust:
    - {topic: vehicle_thrust_setpoint, fields: {thrust: "xyz[2]"}, scale: -100}
    - {topic: actuator_controls_0, fields: {thrust: "control[3]"}, scale: 100}
    - {topic: vehicle_rates_setpoint, fields: {thrust: "thrust_body[2]"}, scale: -100}
    - {topic: vehicle_rates_setpoint, fields: {thrust: thrust}, scale: 100}
  position_setpoint:
    - {topic: trajectory_setpoint, world: ned, fields: {p: position, v: velocity, yaw: yaw}}
    - {topic: trajectory_setpoint, world: ned, fields: {p: "x,y,z", v: "vx,vy,vz", yaw: yaw}}
    # the position controller's output: its velocity counts only where no position is set
    - {topic: vehicle_local_position_setpoint, world: ned, fields: {p: "x,y,z", v: "vx,vy,vz", yaw: yaw}, feedforward: false}
  rc:
    - {topic: input_rc, fields: {channels: values}}
  motors:
    - {topic: actuator_motors, fields: {outputs: control}, range: [0, 1]}
    - {topic: actuator_outputs, fields: {outputs: output}}        # PWM us: range from PWM_MAIN_MIN/MAX or PWM_MIN/MAX
  state:
    - {topic: vehicle_status, fields: {arming_state: arming_state}}
    - {topic: actuator_armed, fields: {armed: armed}}
  landed:
    - {topic: vehicle_land_detected, fields: {landed: landed}}
  hover_estimate:
    - {topic: hover_thrust_estimate, fields: {thrust: hover_thrust, valid: valid}, scale: 100}
