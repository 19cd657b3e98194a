meta:
  name: tuned_da
  preset: da
  note: No trial of the equal-effort search beat the paper's gains, so this profile
    IS the paper's table (loading it sets the preset and the defaults). Of the other
    23 trials 5 crashed, 12 broke the chatter limit and 6 flew but scored worse (the
    best of them 0.0328 m) than the paper's 0.0287 m.
  identical_to_paper: true
  trial_outcomes:
    crashed: 5
    over_chatter_limit: 12
    feasible_not_better: 6
    better_than_paper: 0
    best_feasible_other_m: 0.03279754840060825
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
    da.lambda_z:
    - 30.0
    - 400.0
    - log
    da.accel_cutoff_hz:
    - 5.0
    - 40.0
    - log
  best_trial: 0
  feasible: true
  score_tuned_m: 0.028722896765716485
  score_paper_gains_m: 0.028722896765716485
  paper_gains_feasible: true
  date_utc: '2026-12-25'
  git_commit: 943c574f2bd4224911bf91fd973b0d6af943e115+dirty
