name: grasp_offcentre_4
description: "Off-centre setting 4: w1 in the jaw with w2 hung behind the frame (-0.45 m), nearly balancing the pitch torque."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.10, where: jaw, name: w1}
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.15, offset: [-0.45, 0.0, -0.15], name: w2}
  - at: {phase: hover, after: 18}
    release: {name: w1}
  - at: {phase: hover, after: 18}
    release: {name: w2}
