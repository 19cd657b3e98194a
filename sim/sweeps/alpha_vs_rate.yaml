# A robustness map: TMAF's alpha against the loop-rate scale, on the 15 N push.
name: alpha_vs_rate
description: "Robustness map: TMAF alpha_z against the loop-rate scale, on the 15 N push"
scenario: hover_push
controllers: [tmdc]
seeds: 2
design: grid
parameters:
  tmaf.alpha_z: {values: [0.3, 0.6, 0.9, 1.2]}
  rates.scale: {values: [0.33, 0.5, 0.75, 1.0]}
metrics:
  push_peak_z: event:push:*:peak_z
  hover_rmse_z: phase:hover:0:rmse_z
maps:
  - {x: tmaf.alpha_z, y: rates.scale, metric: push_peak_z}
  - {x: tmaf.alpha_z, y: rates.scale, metric: crash_rate}
