# The paper's platform (Kumar & Behera, RA-L 2024, "UAV platform specifications"), with its
# off-centre gripper arm. Body frame FLU, origin at the frame's centre in the rotor plane (m).
#
# Geometry choice: the paper's figures conflict (the table's 0.90 x 0.90 m frame and 0.35 m
# rotor-to-rotor distance cannot hold 0.46 m rotors; Fig. 1 says 1.30 x 0.90 m). We keep the
# 0.90 m square frame class and place the hubs 0.47 m apart (arm 0.332 m from the centre, a
# 0.665 m wheelbase), so the 0.46 m rotors clear each other by 1 cm and their tips reach
# 0.93 m across. With the arm and jaw the vehicle is 1.5 m long, as in the paper.
name: paper_quad
description: 2.5 kg quadrotor, 0.46 m rotors, 0.9 kg off-centre gripper arm (3.4 kg flying)

airframe:
  mass: 2.5
  size: [0.90, 0.90, 0.45]
  inertia: [0.085, 0.085, 0.150]    # kg m^2, a 0.9 m class X frame with battery in the centre
  cog: [-0.08, 0.0, -0.03]         # battery slid aft to counter the arm, as builders balance it
  gear_height: 0.30                 # skids 0.30 m below the rotor plane; 0.15 m of stack above

rotors:
  radius: 0.23
  arm_length: 0.3323
  max_thrust: 16.0                  # N each: 64 N total, hover with gripper at 52 %
  motor_tau: 0.040
  torque_coefficient: 0.016
  hub_height: 0.0

drag:
  linear: [0.30, 0.30, 0.45]        # N per m/s
  rotor: 0.010

gripper:
  mass: 0.9
  cog: [0.35, 0.0, -0.14]           # servo and jaw mechanism sit mid-arm
  inertia: [0.003, 0.035, 0.035]
  root: [0.40, 0.0, -0.10]
  jaw: [1.00, 0.0, -0.16]
  finger_length: 0.09
  arm_radius: 0.015

battery:
  sag_per_minute: 0.005
  half_charge_factor: 0.80
  aged_factor: 0.75
  aged_sag_per_minute: 0.012

sensors:
  position_hz: 30.0                 # onboard visual SLAM
  position_noise: 0.01
  position_latency: 0.030
  imu_hz: 80.0
  accel_noise: 0.08
  accel_bias: 0.05
  gyro_noise: 0.005
  gyro_bias: 0.002
  attitude_noise: 0.003
  vibration: 0.0                  # m/s^2 peak one rotor's imbalance gives at hover thrust; 0 = balanced
  vibration_hz: 65.0              # rotor rate at hover thrust (18-inch propellers)
  vibration_vertical: 0.5         # z share of the vibration

flight_controller:                  # tuned with the gripper on, never told about payloads
  rate_hz: 500.0
  attitude_p: [6.0, 6.0]
  rate_p: [18.0, 18.0, 8.0]
  rate_i: [12.0, 12.0, 4.0]
  rate_d: [0.6, 0.6, 0.0]
  rate_i_max: 25.0
  max_rate: [3.0, 3.0, 1.5]

physics_hz: 1000.0
