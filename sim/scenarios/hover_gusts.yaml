name: hover_gusts
description: "Hover with the gripper in Dryden-type wind gusts, 0.4 N RMS per horizontal axis."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
events:
  - at: 0
    gusts: {rms: 0.4, tau: 0.5}
