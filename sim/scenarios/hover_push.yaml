name: hover_push
description: "TMDC vs DA, a sudden 15 N downward push for 0.3 s in hover with the gripper (paper peak z offset TMDC 0.07 m, DA 0.25 m)."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 16}
  - land: {}
events:
  - at: {phase: hover, after: 8.0}
    push: {force: [0, 0, -15], duration: 0.3}
