name: hover_slam_dropout
description: "Hover with the gripper; the SLAM position is lost for 1 s, then its latency doubles to 60 ms."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 20}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    sensor: {dropout: 1.0}
  - at: {phase: hover, after: 12}
    sensor: {latency: 0.06}
