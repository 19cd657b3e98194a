meta:
  name: tuned_mi
  preset: mi
  note: Equal-effort tuning by `tmdc-console bench`; load it with the matching preset.
  identical_to_paper: false
  trial_outcomes:
    crashed: 9
    over_chatter_limit: 0
    feasible_not_better: 0
    better_than_paper: 14
    best_feasible_other_m: 0.09403572754756373
  method: 'seeded random search: trial 0 = paper gains, 1/2 uniform in the box, 1/4
    local sigma 0.3, 1/4 local sigma 0.15 (unit box)'
  budget_trials: 24
  runs: 48
  tuning_seeds:
  - 100
  - 101
  tuning_scenario: bench_tune_mix
  tuning_flight: 'Tuning flight: hover; 15 N push; 0.7 kg centre grasp and release;
    0.25 kg jaw grasp and release.'
  objective: mean over the tuning seeds of the 3-D position RMSE of the hover window
    (m); feasible only without a crash and with quiet-hover chatter <= 0.2 % thrust
    and <= 0.6 deg tilt command (std of the per-call change) on every seed
  space:
    pid_p.kp_z:
    - 0.5
    - 2.5
    - log
    pid_v.kp_z:
    - 0.75
    - 4.0
    - log
    pid_v.ki_z:
    - 0.05
    - 1.25
    - log
    pid_v.kd_z:
    - 0.0
    - 0.8
    - lin
    pid_p.kp_xy:
    - 1.5
    - 5.0
    - log
    pid_v.kp_xy:
    - 1.5
    - 6.0
    - log
    pid_v.ki_xy:
    - 0.1
    - 1.5
    - log
  best_trial: 4
  feasible: true
  score_tuned_m: 0.09403572754756373
  score_paper_gains_m: null
  paper_gains_feasible: false
  date_utc: '2026-12-25'
  git_commit: 943c574f2bd4224911bf91fd973b0d6af943e115+dirty
pid_p:
  kp_x: 4.6
  kp_y: 4.6
  kp_z: 2.15
pid_v:
  kp_x: 2.8
  kp_y: 2.8
  kp_z: 3.7
  ki_x: 0.17
  ki_y: 0.17
  ki_z: 0.31
  kd_z: 0.1
