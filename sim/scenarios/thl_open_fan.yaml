name: thl_open_fan
description: "Paper table 'Takeoff-Hover-Land', Open_ws+Fan: an overhead fan pushes down on the hover point."
vehicle: paper_quad_bare
workspace: open
phases:
  - takeoff: {z: 0.5, vz: 0.20}
  - hover: {z: 0.5, duration: 15}
  - land: {vz: -0.10}
events:
  - at: 0
    fan: {enabled: true, strength: 10, turbulence: 2, center: [0, 0], radius: 0.6}
