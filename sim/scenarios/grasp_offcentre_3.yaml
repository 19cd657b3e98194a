name: grasp_offcentre_3
description: "Off-centre setting 3: w1 then w2 in the jaw (0.25 kg at 1.0 m), released together."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.10, where: jaw, name: w1}
  - at: {phase: hover, after: 10}
    grasp: {mass: 0.15, offset: [1.0, 0.0, -0.10], name: w2}
  - at: {phase: hover, after: 18}
    release: {name: w2}
  - at: {phase: hover, after: 18}
    release: {name: w1}
