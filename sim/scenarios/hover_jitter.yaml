name: hover_jitter
description: "Hover with the gripper while every controller loop runs with +-5 ms execution jitter."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
events:
  - at: 0
    rates: {scale: 1.0, jitter_ms: 5}
