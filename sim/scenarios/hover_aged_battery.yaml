name: hover_aged_battery
description: "Hover with the gripper on an aged battery (less thrust for the same command, faster sag)."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
events:
  - at: 0
    battery: {level: aged}
