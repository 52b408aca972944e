name: paper-hex-design-passive
description: >
  The paper's vehicle (paper-hex) pushing a ceiling over the range a designer
  expects: tilt up to 12 deg at any azimuth, friction 0.1-1.2, disturbance
  torque up to 0.6 N m, 5-25 N, 3 % mass and 10 % inertia error, attitude bias
  up to 1 deg, 3 % rotor thrust spread.  The same draws as paper-hex-design
  (same seed), with the paper's passive hold: control.foot_balance off.
base: paper-group2
seed: 1
runs: 300
timeout: 120          # s of wall time per run
duration: 30          # s of simulation at most
gm_sigma_deg: 0.5     # the scenario's Gauss-Markov attitude error, counted 2 sigma into beta_max
config_overrides:
  control: {foot_balance: 'off'}
parameters:
  tilt_deg: {uniform: [0.0, 12.0]}
  azimuth_deg: {uniform: [0.0, 360.0]}
  mu_s: {uniform: [0.1, 1.2]}
  tau_d: {uniform: [0.0, 0.6]}
  f_ref: {uniform: [5.0, 25.0]}
  d_r: 0.0525
  mass_error: {normal: [0.0, 0.03, -0.1, 0.1]}
  inertia_error: {normal: [0.0, 0.1, -0.3, 0.3]}
  thrust_spread: 0.03
  attitude_bias_deg: {uniform: [0.0, 1.0]}
mission:
  - {at: 0.5, do: arm}
  - {at: 1.0, do: offboard}
  - {at: 3.0, do: enable}
  - {at: 5.0, do: push}
  - {do: wait_state, state: ALIGNED, timeout: 12.0}
  - {do: hold, duration: 3.0}
  - {do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 12.0}
