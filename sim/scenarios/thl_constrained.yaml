name: thl_constrained
description: "Paper table 'Takeoff-Hover-Land', Constrained_ws: walls 10 cm from the vehicle either side in y."
vehicle: paper_quad_bare
workspace: constrained
phases:
  - takeoff: {z: 0.5, vz: 0.20}
  - hover: {z: 0.5, duration: 15}
  - land: {vz: -0.10}
