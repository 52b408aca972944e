name: fault-push
description: "The base of the fault runs: group 2 (mu_S 0.6), 20 N push, aligned by about 10.6 s, held until 16 s, released."
config: paper-hex
config_overrides:
  contact: {mu_s: 0.6, beta_max_deg: 6.0}
  force: {target: 20.0}
  interlocks: {allow_unsafe: false}
  approach: {max_distance: 0.4}  # the no-surface fault's no-contact abort comes before the release
duration: 28.0
surface:
  gap: 0.06
  tilt_deg: [0.0, 6.0]
  mu_s: 0.6
  mu_k: 0.48
disturbance:
  torque_amplitude: 0.3
  bandwidth_hz: 0.5
  oppose_fraction: 0.0
plant:
  mass_scale: 1.03
  inertia_scale: 1.10
  com_error: [0.004, -0.003, 0.006]
  thrust_scale: 0.97
  motor_tau: 0.03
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
  - {at: 2.0, do: enable}
  - {at: 3.0, do: push}
  - {do: wait_state, state: ALIGNED, timeout: 12.0}
  - {at: 16.0, do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 6.0}
