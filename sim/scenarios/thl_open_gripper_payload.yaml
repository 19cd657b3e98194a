name: thl_open_gripper_payload
description: "Paper table 'Takeoff-Hover-Land', Open_ws+Gripper+Payload: 0.7 kg held at the centre from the start."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5, vz: 0.20}
  - hover: {z: 0.5, duration: 15}
  - land: {vz: -0.10}
events:
  - at: 0
    grasp: {mass: 0.7, where: centre, name: centre_payload}
