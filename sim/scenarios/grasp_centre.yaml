name: grasp_centre
description: "Grasp 0.7 kg at the centre in hover (+21 % on the 3.4 kg vehicle, +64 % over the bare frame), release it 12 s later."
vehicle: paper_quad
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 26}
  - land: {}
events:
  - at: {phase: hover, after: 6}
    grasp: {mass: 0.7, where: centre, name: centre}
  - at: {phase: hover, after: 18}
    release: {name: centre}
