name: paper-tip-off
description: "A light push (5.5 N) on a ceiling tilted 8.2 deg, interlocks off (Condition 1 fails at eta 0.4, holds at 1): on one foot the vehicle turns off its feet instead of pivoting onto them, and must abort (tilt-away) before the EE face reaches the ceiling, then end clear. The design campaign's run 17 (paper-hex-design), rounded."
config: paper-hex
config_overrides:
  contact: {mu_s: 0.87, beta_max_deg: 6.0}
  force: {target: 5.5}
  interlocks: {allow_unsafe: true}
duration: 30.0
surface:
  gap: 0.12
  tilt_deg: 8.2
  tilt_azimuth_deg: 115.0
  mu_s: 0.87
  mu_k: 0.70
disturbance:
  torque_amplitude: 0.03
  bandwidth_hz: 0.5
plant:
  mass_scale: 1.0
  inertia_scale: 0.82
  com_error: [0.004, -0.003, 0.006]
  thrust_scale: 0.97
  motor_tau: 0.03
  ceiling_effect: true
  thrust_spread: 0.03
noise:
  position: 0.0005
  velocity: 0.005
  attitude_deg: 0.05
  rate: 0.002
  delay: 0.002
  attitude_bias_deg: 0.76
  feet_noise_n: 0.03
  feet_offset_counts: [-2000, 2000]
mission:
  - {at: 0.5, do: arm}
  - {at: 1.0, do: offboard}
  - {at: 3.0, do: enable}
  - {at: 5.0, do: push}
  - {do: wait_state, state: ALIGNED, timeout: 12.0}
  - {do: hold, duration: 3.0}
  - {do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 12.0}
