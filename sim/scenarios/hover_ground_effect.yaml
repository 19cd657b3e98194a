name: hover_ground_effect
description: "TMDC vs DA in ground effect (paper: 0.02 / 0.11 m vs 0.12 / 0.30 m RMSE / peak). The rotor plane sits 0.30 m above the skids, so hovering at z* = 0.10 m puts the rotors 0.40 m above the ground, under one rotor diameter (0.46 m); the metric is the second hover."
vehicle: paper_quad_bare
workspace: open
phases:
  - takeoff: {z: 0.5}
  - hover: {z: 0.5, duration: 4}
  - hover: {z: 0.10, duration: 20}
  - land: {}
