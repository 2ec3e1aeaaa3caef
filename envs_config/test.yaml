# Coarse configuration for the test suite: same physics, small mesh, short pre-heat.
name: test
geometry:
  root_chord: 5.2
  le_sweep_deg: 34.0
  te_sweep_deg: 18.0
  thickness_ratio: 0.04
  span: 2.3
  spar_chord_fractions: [0.25, 0.5, 0.75]
  rib_span_fractions: [0.0, 1.0]
  attachment_radius: 0.8
  attachment_span: 1.0
mesh: {n_chord: 8, n_span: 4, n_web: 1}
flight: {mach: 6.5, altitude_km: 35.0, alpha_deg: 2.0}
time: {dt_ae: 0.001, dt_ht: 0.001, dt_at: 0.1, preheat: 100.0, preheat_dt: 1.0}
thermal:
  n_shield: 1
  n_insulation: 2
  n_skin: 1
  n_snapshot_runs: 4
  snapshot_duration: 100.0
  snapshot_dt: 2.0
  max_pod_modes: 12
rom: {n_modes: 6, n_ldrv: 3, n_kriging_samples: 12, n_kriging_dims: 2,
     vibration_basis: pooled, pool_modes_per_state: 4}
coupling: {tol: 1.0e-9, max_iter: 20}
