name: no-surface
description: "Push into air: nothing to touch within the approach limit."
config: paper-hex
surface: {present: false}
duration: 30.0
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
  - {at: 3.0, do: enable}
  - {at: 5.0, do: push}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 20.0}
