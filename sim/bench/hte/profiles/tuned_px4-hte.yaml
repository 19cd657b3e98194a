meta:
  name: tuned_px4-hte
  preset: px4-hte
  note: Equal-effort tuning by `tmdc-console bench`; load it with the matching preset.
  identical_to_paper: false
  trial_outcomes:
    crashed: 4
    over_chatter_limit: 5
    feasible_not_better: 10
    better_than_paper: 4
    best_feasible_other_m: 0.07163646223532452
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
    px4.mpc_z_p:
    - 0.5
    - 1.5
    - log
    px4.mpc_z_vel_p_acc:
    - 2.0
    - 8.0
    - log
    px4.mpc_z_vel_i_acc:
    - 0.2
    - 3.0
    - log
    px4.mpc_z_vel_d_acc:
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
    px4.hte_ht_noise:
    - 0.001
    - 0.05
    - log
    px4.hte_acc_gate:
    - 2.0
    - 6.0
    - lin
  best_trial: 23
  feasible: true
  score_tuned_m: 0.07163646223532452
  score_paper_gains_m: 0.11033901364005738
  paper_gains_feasible: true
  date_utc: '2026-12-25'
  git_commit: 943c574f2bd4224911bf91fd973b0d6af943e115+dirty
pid_p:
  kp_x: 3.2
  kp_y: 3.2
pid_v:
  kp_x: 1.7
  kp_y: 1.7
  ki_x: 1.5
  ki_y: 1.5
px4:
  hte_ht_noise: 0.0042
  hte_acc_gate: 2.3
  mpc_z_p: 0.51
  mpc_z_vel_p_acc: 6.87
  mpc_z_vel_i_acc: 0.497
