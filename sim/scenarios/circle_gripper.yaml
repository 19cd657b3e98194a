name: circle_gripper
description: "Circular trajectory of radius 0.7 m in 20 s at 0.5 m with the gripper (the paper's trajectory experiment)."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 5}
  - circle: {radius: 0.7, period: 20, laps: 1, z: 0.5}
  - hover: {x: 0.0, z: 0.5, duration: 5}
  - land: {}
