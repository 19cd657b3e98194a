name: grasp_offcentre_5
description: "Off-centre setting 5: w2 hung 0.35 m to the left of the arm (a roll torque as well as pitch)."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.15, offset: [0.6, 0.35, -0.15], name: w2}
  - at: {phase: hover, after: 18}
    release: {name: w2}
