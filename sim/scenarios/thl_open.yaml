name: thl_open
description: "Paper table 'Takeoff-Hover-Land', Open_ws (2.5 m ceiling)."
vehicle: paper_quad_bare
workspace: open
phases:
  - takeoff: {z: 0.5, vz: 0.20}
  - hover: {z: 0.5, duration: 15}
  - land: {vz: -0.10}
