name: grasp_offcentre_1
description: "Off-centre setting 1: w1 (0.10 kg) grasped in the jaw, 1.0 m ahead of the centre, then released."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.10, where: jaw, name: w1}
  - at: {phase: hover, after: 18}
    release: {name: w1}
