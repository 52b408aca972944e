name: wall-saturation
description: "wall 4 deg, mu 0.7, 0.2 N m, a 20 N push with the push envelope switched off (limits.control_margin 0; max_force 30 N so that the touchdown transient does not abort first): the rotors saturate from the first contact, the push aborts for saturation and must end clear, without capsize, with a bounded command."
config: wall-hex
config_overrides:
  limits: {control_margin: 0.0, max_force: 30.0}
duration: 30.0
surface:
  gap: 0.12
  tilt_deg: 4.0
  mu_s: 0.7
  mu_k: 0.56
disturbance: {torque_amplitude: 0.2, bandwidth_hz: 0.5, oppose_fraction: 0.0}
plant:
  mass_scale: 1.03
  inertia_scale: 1.10
  com_error: [0.004, -0.003, 0.006]
  thrust_scale: 0.97
noise:
  delay: 0.002
  attitude_bias_deg: 0.5
  feet_noise_n: 0.03
  feet_offset_counts: [-2000, 2000]
mission:
  - {at: 0.5, do: arm}
  - {at: 1.0, do: offboard}
  - {at: 3.0, do: enable}
  - {at: 5.0, do: push, force: 20.0}
  - {do: wait_state, state: ABORTING, timeout: 15.0}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
