name: paper-group1
description: "Paper group 1: |beta| range A [0, 6 deg], mu_S ~ 0.1. Condition 1 fails on purpose (mu_lim/eta = 0.53)."
config: paper-hex
config_overrides:
  contact: {mu_s: 0.1, beta_max_deg: 6.0}
  force: {target: 20.0}
  interlocks: {allow_unsafe: true}
duration: 60.0
surface:
  gap: 0.12
  tilt_deg: [0.0, 6.0]
  mu_s: 0.1
  mu_k: 0.08
disturbance:
  torque_amplitude: 0.2
  bandwidth_hz: 0.5
  oppose_fraction: 0.0
plant:
  mass_scale: 1.03
  inertia_scale: 1.10
  com_error: [0.004, -0.003, 0.006]
  thrust_scale: 0.97
  motor_tau: 0.03
  ceiling_effect: true  # the paper pushes a ceiling
noise:
  position: 0.0005
  velocity: 0.005
  attitude_deg: 0.05
  rate: 0.002
  delay: 0.002
  attitude_bias_deg: 0.5
  feet_noise_n: 0.03
  feet_offset_counts: [-2000, 2000]
mission:
  - {at: 0.5, do: arm}
  - {at: 1.0, do: offboard}
  - {at: 3.0, do: enable}
  - {at: 5.0, do: push}
  - {do: wait_state, state: ALIGNED, timeout: 20.0}
  - {do: hold, duration: 5.0}
  - {do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
