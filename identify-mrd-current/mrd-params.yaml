# Identified by `damp-by-wire identify --model mrd` (seed 1).
# Data: shared/data/utfsm-mr-damper (M. Quiroz 2022, DanielMaurelE/vRTHS_AMBC_MRdamper, MIT licence).
# Rule `current`: train `kind=sine,current_a=0|0.5|1`, validate `kind=sine,current_a=0.25|0.75`.
# Validation NRMSE: worst 0.185 (5mm3Hz0x25A), median 0.113, over 12 tests.
# Only the keys the fit changes; read it after the project's files (simulate --params FILE).
# gas_force_n is not written: the published forces have their mean removed.
damper:
  ros__parameters:
    mrd:
      # alpha0 [N]: yield force at 0 A (|z| <= 1). fitted, standard error 3.8633e0 N.
      hysteretic_force_n_at_0a: 112.85068772721256
      # alpha1 [N/A]: its growth with current. fitted, standard error 2.4484e1 N/A.
      hysteretic_force_n_per_a: 881.7842336760166
      # c00 [N s/m]: post-yield viscous slope at 0 A. fitted, standard error 9.1945e1 N s/m.
      viscous_damping_n_s_per_m_at_0a: 1174.736419359973
      # c01 [N s/(m A)]: its growth with current. fitted, standard error 5.7655e2 N s/(m A).
      viscous_damping_n_s_per_m_per_a: 5951.644495123994
      # k00 [N/m]. fitted, standard error 1.4929e2 N/m.
      stiffness_n_per_m_at_0a: 647.5762411917698
      # k01 [N/(m A)]. fitted, standard error 9.4011e2 N/(m A).
      stiffness_n_per_m_per_a: 41.83949142367055
      bouc_wen:
        # A [1/m] = beta + gamma, so |z| <= 1; 1/A is the pre-yield stroke. fitted, standard error 8.2967e2 1/m.
        a_per_m: 8170.67047688734
        # beta [1/m]. fitted, standard error 8.2967e2 1/m.
        beta_per_m: -8170.67047688734
        # gamma [1/m]. fitted, standard error 1.6593e3 1/m.
        gamma_per_m: 16341.34095377468
        # n [-]. fitted, on a bound: no standard error.
        n: 1.0
