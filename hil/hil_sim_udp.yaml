# HIL simulation: the flight controller's firmware flies on sensors made by this console's
# PyBullet world (tmdc-console hil fly --hil-sim), and TMDC sends it offboard set points.
name: hil_sim_udp
description: HIL simulation over UDP 14560 (console world -> FC sensors, FC motors -> world)
url: udpin:127.0.0.1:14560
hil:
  vehicle: paper_quad
  sensor_hz: 250                # HIL_SENSOR
  gps_hz: 10                    # HIL_GPS
  state_hz: 50                  # HIL_STATE_QUATERNION
  lockstep: true                # when the FC's HIL_ACTUATOR_CONTROLS carry the LOCKSTEP flag
  lockstep_timeout: 0.05
  home: [47.397742, 8.545594, 488.0]
  motor_map: null               # controls[] index per rotor (vehicle order); null = identity
