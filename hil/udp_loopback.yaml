# The console on UDP loopback: the flight controller (or the test vehicle, or a router such as
# MAVProxy / mavlink-router) sends to 127.0.0.1:14540, PX4's "onboard" (offboard API) port.
# Every key of a link profile is shown here with its default; see tmdc_console/hil/profile.py.
name: udp_loopback
description: console listens on UDP 14540 (PX4 onboard port); test vehicle / SITL / router sends to it
url: udpin:127.0.0.1:14540      # udpin: bind; lock to the first vehicle HEARTBEAT's sender
peer: null                      # udpin only: the vehicle's IPv4:PORT, e.g. 127.0.0.1:14580 (null: first heard)
baud: 921600                    # serial links only
source_system: 1                # a companion computer shares the autopilot's system id ...
source_component: 191           # ... as MAV_COMP_ID_ONBOARD_COMPUTER
target_system: 1
target_component: 1             # the autopilot
dialect: common
mavlink: 2
rates:
  setpoint: 100                 # SET_ATTITUDE_TARGET per s (>= 50)
  heartbeat: 1
  timesync: 2                   # TIMESYNC pings for the round-trip time
  streams:                      # requested with MAV_CMD_SET_MESSAGE_INTERVAL (0 = off)
    HIGHRES_IMU: 100
    ATTITUDE: 100
    LOCAL_POSITION_NED: 50
    EXTENDED_SYS_STATE: 5
    SYS_STATUS: 2
trigger: HIGHRES_IMU            # the loop wakes on each sample of this stream
position: LOCAL_POSITION_NED    # or ODOMETRY
imu: HIGHRES_IMU                # or SCALED_IMU
safety:
  thrust_min: 0                 # % of max thrust
  thrust_max: 90
  max_tilt: 0.35                # rad, roll* and pitch* each
  max_yaw_rate: 1.0             # rad/s
  geofence: {x: [-2, 2], y: [-2, 2], z_min: -0.5, z_max: 2.0}   # m, world ENU, origin at take-off
  link_timeout: 0.5             # s without accepted state -> failsafe
  heartbeat_timeout: 3.0        # s without a vehicle HEARTBEAT -> failsafe
  stale_after: 0.1              # s: older or delayed state is never flown on
offboard_warmup: 1.2            # s of set points before the OFFBOARD request (PX4 wants > 1 s)
arm_timeout: 5.0                # s per arming step
zero_origin: true               # world origin = vehicle position when arming
test_hooks: false               # the test vehicle's push hook (MAV_CMD_USER_1); never on a real FC
