name: grasp_offcentre_2
description: "Off-centre setting 2: w2 (0.15 kg) grasped in the jaw, then released."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.15, where: jaw, name: w2}
  - at: {phase: hover, after: 18}
    release: {name: w2}
