name: wall-envelope
description: "wall: a 20 N push is inside limits.max_force (21 N) and both conditions, but leaves the rotors no headroom (limits.control_margin), so it is DENIED; the vehicle waits 10 s in HANDOVER at zero force (it must not drift onto the wall), then the default push is flown and released."
config: wall-hex
duration: 40.0
surface:
  gap: 0.12
  tilt_deg: [0.0, 4.0]
  mu_s: 0.8
  mu_k: 0.64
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
  - {do: hold, duration: 10.0}
  - {do: push}
  - {do: wait_state, state: CONTACT, timeout: 10.0}
  - {do: hold, duration: 2.0}
  - {do: release}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
