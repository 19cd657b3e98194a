name: hover_half_battery
description: "TMDC vs DA: hover on a 50 % battery, 0.8x thrust for the same command (paper: 0.02 m vs 0.15 m)."
vehicle: paper_quad_bare
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
events:
  - at: 0
    battery: {level: half}
