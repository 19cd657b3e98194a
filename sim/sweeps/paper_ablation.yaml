# The paper's ablation figure, one parameter at a time, for TMDC and DA: loop rates x0.33-1.25,
# +-5 ms jitter, TMAF alpha and beta (DA: lambda) x0.75-1.25, PID_p and PID_v gains (all axes) x0.33-1.25. The metric
# is the hover z RMSE (and the push's peak), mean over 3 seeds.
name: paper_ablation
description: "Robustness to loop rates, jitter and gains (the paper's ablation figure)"
scenario: hover_push
controllers: [tmdc, da]
seeds: 3
design: oat
parameters:
  rates.scale: {values: [0.33, 0.5, 0.75, 1.0, 1.25]}
  rates.jitter_ms: {values: [0, 2.5, 5]}
  tmaf.alpha_z: {scale: [0.75, 1.0, 1.25]}
  tmaf.beta_z: {scale: [0.75, 1.0, 1.25]}
  da.lambda_z: {scale: [0.75, 1.0, 1.25]}        # DA's counterpart of alpha
  pid_p.k*: {scale: [0.33, 0.5, 0.75, 1.0, 1.25]}
  pid_v.k*: {scale: [0.33, 0.5, 0.75, 1.0, 1.25]}
metrics:
  hover_rmse_z: phase:hover:0:rmse_z
  push_peak_z: event:push:*:peak_z
