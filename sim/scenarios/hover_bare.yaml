name: hover_bare
description: "TMDC vs DA: hover without the gripper (paper: TMDC 0.03 m, DA 0.16 m RMSE)."
vehicle: paper_quad_bare
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
