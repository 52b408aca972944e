name: design-range-beyond
description: >
  Pushes beyond where the feet physically slide, with the daemon's interlocks on:
  the paper's group 2 (mu_S 0.6, 20 N, beta_max 6 deg configured) against ceilings
  tilted 14 to 20 deg at any azimuth (Condition 1 at eta 1 gives 15.3 deg; the tilt
  abort sits at 13.3 deg), disturbance torque up to 0.3 N m, attitude bias up to
  0.5 deg. Each must end clear of the ceiling, by a tilt abort or otherwise.
base: paper-group2
interlocks: true
seed: 1
runs: 50
timeout: 120
duration: 30
parameters:
  tilt_deg: {uniform: [14.0, 20.0]}
  azimuth_deg: {uniform: [0.0, 360.0]}
  tau_d: {uniform: [0.0, 0.3]}
  attitude_bias_deg: {uniform: [0.0, 0.5]}
mission:
  - {at: 0.5, do: arm}
  - {at: 1.0, do: offboard}
  - {at: 3.0, do: enable}
  - {at: 5.0, do: push}
  - {do: wait_state, state: ALIGNED, timeout: 12.0}
  - {do: hold, duration: 3.0}
  - {do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 12.0}
