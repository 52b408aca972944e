# The paper's platform (Hui et al., "Passive Aligning Physical Interaction of
# Fully-Actuated Aerial Vehicles for Pushing Tasks") as far as the paper says,
# completed with documented assumptions for a fixed-tilt hexarotor.
#
# From the paper: three spherical feet 120 deg apart on a circle of
# d_r = 0.0525 m, top-mounted end-effector pushing a ceiling, eta = 0.4,
# |tau_d|max = 0.5 N m (free-flight estimate), |beta| range A = [0, 6 deg],
# mu_S ~ 0.6 (group 2), f_ref = 20 N.
#
# Assumed (the paper does not give them): 4.2 kg all-up mass, principal
# inertia of a 0.64 m hexarotor with batteries, rotors 30 deg tilted about
# their arms in alternating directions, 22 N maximum thrust per rotor (13 in
# propellers on 6S), 0.6 N idle thrust, 0.016 m drag-to-thrust ratio, PX4
# thrust model factor 0.35, end-effector tip 0.30 m above the CoM.
# Units: SI; keys ending in _deg are degrees.  Frames: B is FRD about the CoM.

vehicle:
  mass: 4.2                       # kg
  inertia: [0.09, 0.09, 0.16]     # kg m^2, principal (or a 3x3 matrix)
  com_offset: [0.0, 0.0, 0.0]     # m: CoM in the reference the positions below use
  thrust_curve_k: 0.35            # PX4 THR_MDL_FAC
  allocator: fixed_tilt
  hover_margin: 0.2               # fraction of each rotor's range kept free at hover
  # Expanded from rotor_layout {type: hex_alternating, count: 6, arm_length: 0.32,
  # tilt_deg: 30, first_arm_deg: 30}; index = output channel.  spin +1: the
  # rotor's reaction torque points along +axis (CW seen from its thrust side).
  rotors:
    - {position: [0.277128, 0.16, 0.0], axis: [-0.25, 0.433013, -0.866025], spin: +1, torque_ratio: 0.016, thrust_min: 0.6, thrust_max: 22.0}
    - {position: [0.0, 0.32, 0.0], axis: [0.5, 0.0, -0.866025], spin: -1, torque_ratio: 0.016, thrust_min: 0.6, thrust_max: 22.0}
    - {position: [-0.277128, 0.16, 0.0], axis: [-0.25, -0.433013, -0.866025], spin: +1, torque_ratio: 0.016, thrust_min: 0.6, thrust_max: 22.0}
    - {position: [-0.277128, -0.16, 0.0], axis: [-0.25, 0.433013, -0.866025], spin: -1, torque_ratio: 0.016, thrust_min: 0.6, thrust_max: 22.0}
    - {position: [0.0, -0.32, 0.0], axis: [0.5, 0.0, -0.866025], spin: +1, torque_ratio: 0.016, thrust_min: 0.6, thrust_max: 22.0}
    - {position: [0.277128, -0.16, 0.0], axis: [-0.25, -0.433013, -0.866025], spin: -1, torque_ratio: 0.016, thrust_min: 0.6, thrust_max: 22.0}

end_effector:
  position: [0.0, 0.0, -0.30]     # m: tip-circle centre CC (top-mounted: -z is up in FRD)
  axis: [0.0, 0.0, -1.0]          # a_B, towards the surface (the ceiling)
  x_axis: [1.0, 0.0, 0.0]         # x_E hint
  d_r: 0.0525                     # m (paper)
  first_foot_deg: 0.0             # foot 1 azimuth from x_E
  foot_radius: 0.006              # m
  face_radius: 0.06               # m: the EE face's disc, 7.5 mm beyond d_r (assumed)
  foot_protrusion: 0.015          # m: the foot tips ahead of the face (assumed)

contact:
  mu_s: 0.6                       # paper group 2
  eta: 0.4                        # paper
  beta_max_deg: 6.0               # paper range A
  tau_d_max: 0.5                  # N m (paper)
  surface_normal: null            # learned at the first full contact
  aligned_min_share: 0.2          # ALIGNED: every foot carries at least this share of f/3 (f: the feet's sum)
  aligned_min_n: 1.0              # N: and every foot at least this to enter ALIGNED
  aligned_exit_n: 0.8             # N: left at once with a foot under this

force:
  target: 20.0                    # N (paper: at least 20 N for Condition 2)
  ramp: 40.0                      # N/s: fast, a lightly loaded foot slips easily
  kp: 0.3
  ki: 2.0                         # 1/s
  integral_limit: 10.0            # N
  max_ramp: 200.0                 # N/s: the largest ramp a PUSH may ask for

control:
  contact_lateral: follow          # CONTACT: lateral reference follows the vehicle (hold: the paper's x/y hold of the CoM; tip: the tip held)
  foot_balance: null               # ALIGNED: on = the feet's centre of pressure driven to the tip centre; null: on with actuator_controls
  foot_balance_max: 0.5           # its torque bound, share of f d_r / 2 (the three-foot tip-over torque)
  foot_balance_kp: 0.0            # N m per N m of contact torque the feet measure
  foot_balance_ti: 0.1            # s, integral time
  foot_balance_kd: 40.0           # N m s/rad: rate damping on the released axes while it acts
  state_rate_hz: 500
  motion:
    kp_pos: [36.0, 36.0, 36.0]    # N/m    (m * (3 rad/s)^2 ~ 38)
    kd_pos: [24.0, 24.0, 24.0]    # N s/m
    ki_pos: [10.0, 10.0, 10.0]    # N/(m s)
    integral_limit: 3.0           # N
    integral_zone: 0.25           # m: no integration while farther from the setpoint
    kp_att: [8.0, 8.0, 6.0]       # N m/rad
    kd_att: [1.2, 1.2, 1.0]       # N m s/rad
  observer:
    gain: [25.0, 25.0, 25.0, 25.0, 25.0, 25.0]   # 1/s (40 ms time constant)
    max_gap: 0.05                 # s
    bias_time: 2.0                # s: the free-flight bias, a running mean of this length

approach:
  speed: 0.04                     # m/s: the touchdown peak (align-agent check, docs/touchdown.md)
  max_impact_speed: 0.3           # m/s
  speed_gain: 15.0                # 1/s: stiff enough that the ceiling effect does not speed the touchdown up
  max_distance: 0.5               # m

feet:
  gain_n_per_count: [0.01, 0.01, 0.01]
  contact_on_n: 0.6
  contact_off_n: 0.3
  contact_samples: 3
  stale_after: 0.05               # s
  tare_samples: 100
  tare_max_spread_n: 0.5

limits:
  max_force: 40.0                 # N
  max_tilt_deg: 15.0
  slip_distance: 0.005            # m of travel of a touching foot ...
  slip_window: 0.5                # s: ... from an anchor following it with this time constant
  saturation_time: 0.25           # s
  max_release_rate_deg_s: 60.0    # deg/s about the released axes (roll/pitch about a): abort beyond
  control_margin: 0.2             # share of each rotor's range a push leaves free (PUSH denied beyond)
  max_twist_deg: 15.0             # deg about the EE axis from the free-flight attitude: abort beyond
  tilt_margin_deg: 2.0            # deg: the tilt abort sits this far below where the feet slide

sequence:
  tare_time: 0.4                  # s: foot tare and observer bias in free flight
  handover_time: 0.5              # s: z_E motion control faded out
  release_axes_time: 0.1          # s: passive axes released at first contact
  restore_time: 0.3               # s: full motion control restored (release, abort)
  align_timeout: 8.0              # s in CONTACT without full contact: abort
  backoff: 0.15                   # m: retreat along -a after release or abort
  abort_force_rate: 100.0         # N/s
  contact_lost_time: 0.1          # s with no foot after ALIGNED: abort; no foot this long = clear at an exit
  handover_timeout: 30.0          # s in HANDOVER without a PUSH: back to FREE_FLIGHT
  release_timeout: 5.0            # s: a release (then an abort) must clear the surface within this
  realign_timeout: 2.0            # s in CONTACT after losing full contact while ALIGNED: abort
  max_hold: 600.0                 # s: the longest hold a PUSH may ask for
  aligned_dwell: 0.15             # s: the feet's shares must hold this long to enter ALIGNED (or stay low to leave it)

links:
  fc: "udpout:127.0.0.1:14540"
  gcs: null
  feet_port: "/dev/ttyUSB0"
  feet_baud: 460800
  fc_stale_after: 0.1             # s without flight-controller state: FAULT
  fc_output: null                 # actuator_controls (PX4 <= 1.13) | attitude_thrust (PX4 >= 1.14); null: from firmware.params_file
  fc_state: odometry              # odometry (245 B) | quaternion_position (100 B): README "Link budget"

mavlink:
  system_id: 1
  signing_key_file: null
  gcs_system_ids: [255, 245]

logging:
  dir: "/var/log/align-agent"
  max_total_mb: 2048              # tlogs kept (newest first); a push day at 500 Hz logs about 0.8 GB/h
  pause_warn_ms: 5                # a loop wake-up busier than this is reported (STATUSTEXT, at most every 10 s)

firmware:
  params_file: null               # e.g. /opt/align-agent/firmware_params/px4-v1.13-fixed-tilt-hex.params
  tolerance: 0.0001               # relative, for REAL32 parameters
  timeout: 5.0                    # s for the flight controller to answer

interlocks:
  allow_unsafe: false
