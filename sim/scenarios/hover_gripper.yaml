name: hover_gripper
description: "TMDC vs DA: hover with the off-centre gripper (paper: 0.02 m vs 0.15 m)."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
