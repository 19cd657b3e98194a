name: thl_open_gripper
description: "Paper table 'Takeoff-Hover-Land', Open_ws+Gripper: the 0.9 kg off-centre arm on."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5, vz: 0.20}
  - hover: {z: 0.5, duration: 15}
  - land: {vz: -0.10}
