name: inspection-ceiling
description: "Inspection: four points on a faceted ceiling (facets tilted 2-8 deg in different directions), a PUSH with a measurement window at each, the command trigger with a fake instrument that fails point 3."
config: paper-hex
config_overrides:
  contact: {mu_s: 0.8, beta_max_deg: 8.0}
  force: {target: 20.0}
  interlocks: {allow_unsafe: false}
  measure:
    trigger: command
    # "python" is the harness's interpreter; on a vehicle, the instrument's own program.
    command: [python, -m, hil.fake_instrument, --delay, "0.3", --fail, "3"]
    duration: 1.0
duration: 90.0
surface:
  gap: 0.12
  mu_s: 0.8
  mu_k: 0.64
  facets:
    - {center: [0.0, 0.0], tilt_deg: 2.0, azimuth_deg: 0.0}
    - {center: [1.0, 0.0], tilt_deg: 6.0, azimuth_deg: 90.0}
    - {center: [1.0, 1.0], tilt_deg: 8.0, azimuth_deg: 200.0}
    - {center: [0.0, 1.0], tilt_deg: 4.0, azimuth_deg: 300.0}
disturbance:
  torque_amplitude: 0.2
  bandwidth_hz: 0.5
plant:
  mass_scale: 1.03
  inertia_scale: 1.10
  com_error: [0.004, -0.003, 0.006]
  thrust_scale: 0.97
  motor_tau: 0.03
  ceiling_effect: true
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
  # point 1 (facet 0): the vehicle starts below it
  - {at: 3.0, do: enable}
  - {do: hold, duration: 1.0}
  - {do: push, force: 20.0, measure: true}
  - {do: wait_measure, timeout: 25.0}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
  # point 2 (facet 1)
  - {do: setpoint, xyz: [1.0, 0.0, -2.0], yaw_deg: 0.0}
  - {do: hold, duration: 4.0}
  - {do: enable}
  - {do: hold, duration: 1.0}
  - {do: push, force: 20.0, measure: true}
  - {do: wait_measure, timeout: 25.0}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
  # point 3 (facet 2): the instrument fails here
  - {do: setpoint, xyz: [1.0, 1.0, -2.0], yaw_deg: 0.0}
  - {do: hold, duration: 4.0}
  - {do: enable}
  - {do: hold, duration: 1.0}
  - {do: push, force: 20.0, measure: true}
  - {do: wait_measure, timeout: 25.0}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
  # point 4 (facet 3)
  - {do: setpoint, xyz: [0.0, 1.0, -2.0], yaw_deg: 0.0}
  - {do: hold, duration: 4.0}
  - {do: enable}
  - {do: hold, duration: 1.0}
  - {do: push, force: 20.0, measure: true}
  - {do: wait_measure, timeout: 25.0}
  - {do: wait_state, state: FREE_FLIGHT, timeout: 15.0}
