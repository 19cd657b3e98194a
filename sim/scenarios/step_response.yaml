name: step_response
description: "Set-point steps in z, then x, then yaw, with the gripper, for rise time, overshoot and settling."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 5}
  - step: {axis: z, by: 0.3, duration: 8}
  - step: {axis: z, by: -0.3, duration: 8}
  - step: {axis: x, by: 0.5, duration: 8}
  - step: {axis: x, by: -0.5, duration: 8}
  - step: {axis: yaw, to: 1.0, duration: 6}
  - land: {}
