# A sweep (scripts/sweep.sh config/sweeps/wind.yaml; docs/sweeps.md): both laws on the paper's
# mission in config/wind.yaml's air (turbulence, shear and its 4 m/s gust at 20 s), against the mean
# wind, three seeds of the turbulence each: 4 x 2 x 3 = 24 runs of the single-process loop, about
# 8 minutes on 2 workers. The load's error in cruise is ||p_load - p_L(gamma_mean)||.
name: wind
scenario: config/wind.yaml
grid:
  wind.mean.speed: [1.2, 2.5, 5.0, 6.5]      # [m/s] at 10 m (turbulence needs a mean wind to carry it)
  load_control.law: [paper, tilt]
seeds:
  keys: [wind.turbulence.seed]
  values: [1, 2, 3]
metrics: [load_error_rmse, load_error_max, tension_spread_max, slack_transitions_after_2s]
