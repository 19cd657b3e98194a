# Rotor vibration on the accelerometer: does it hurt DA more than TMAF, as the paper argues?
# The paper's case against DA is its accelerometer: DA wants high rates and then "the
# accelerometer noise jumps in". Here each rotor's imbalance shakes the IMU at the rotor's speed
# (65 Hz at hover) and the 80 Hz IMU aliases it to a slow wobble; the values are the peak
# acceleration one rotor gives at hover thrust, before the IMU's averaging (about 1-3 m/s^2 on a
# well-balanced large quad, 10+ with a chipped propeller).
name: vibration
description: "Rotor vibration on the accelerometer, every controller, on the 15 N push"
scenario: hover_push
controllers: [tmdc, da, tmaf-gt, mi]
seeds: 3
design: oat
parameters:
  sensor.vibration: {values: [0, 2, 4, 8, 16]}
metrics:
  hover_rmse_z: phase:hover:0:rmse_z
  push_peak_z: event:push:*:peak_z
  chatter_thrust: run:chatter_thrust_pct
