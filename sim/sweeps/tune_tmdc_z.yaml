# Auto-tune TMDC's vertical loop against the worst of a push and a centre grasp.
name: tune_tmdc_z
description: "Auto-tune TMDC's z gains against the worst of a push and a centre grasp"
controller: tmdc
suite: [hover_push, grasp_centre]
space:
  tmaf.alpha_z: {range: [0.2, 2.4], log: true}
  tmaf.beta_z: {range: [0.0, 0.08]}
  pid_v.kp_z: {range: [0.5, 4.0], log: true}
  pid_p.kp_z: {range: [0.4, 3.0], log: true}
cost:
  metrics: [event:push:*:peak_z, event:grasp:*:peak_z]
  reduce: max
  crash_penalty: 1.0
  chatter_limit: 0.5
seeds: {tune: [100, 101], holdout: [0, 1, 2]}
trials: 30
