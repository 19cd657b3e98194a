name: hover_slow_rates
description: "Hover with the gripper with every controller rate scaled to 0.33x (PID_p 10 Hz, PID_v 20 Hz, TMAF 26 Hz)."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
events:
  - at: 0
    rates: {scale: 0.33, jitter_ms: 0}
