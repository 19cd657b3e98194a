name: grasp_heavy
description: "Grasp a heavy 1.2 kg payload at the centre (+84 % over the bare frame; paper: thrust ~55 % -> 70 %), release it 12 s later."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 1.2, where: centre, name: heavy}
  - at: {phase: hover, after: 18}
    release: {name: heavy}
