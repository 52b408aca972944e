name: paper-unsafe-c2
description: "Condition 2 violated on purpose: ceiling tilted 2 deg, mu_S 0.2, a constant 0.415 N m about body x, PUSH 13.1 N (Condition 2 needs 16.1 N at the configured 6 deg), interlocks.allow_unsafe. Must end without a crash, with a named abort reason, clear of the surface."
config: paper-hex
config_overrides:
  contact: {mu_s: 0.2, beta_max_deg: 6.0, tau_d_max: 0.415}
  force: {target: 13.1}
  interlocks: {allow_unsafe: true}
duration: 60.0
surface:
  gap: 0.12
  tilt_deg: 2.0
  mu_s: 0.2
  mu_k: 0.16
disturbance:
  torque_amplitude: 0.0
  constant_torque_body: [0.415, 0.0, 0.0]
  constant_torque_start_s: 6.0  # after the tare (ends ~4.9 s of sim time), before the push (~6.5 s): a disturbance, not a model error the bias learns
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
  - {at: 5.0, do: push, force: 13.1}
  - {do: wait_state, state: ALIGNED, timeout: 12.0}
  - {do: hold, duration: 3.0}
  - {do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
