# An inspection mission for `align-hil serve --scenario inspection-ceiling`: one point under
# each facet of its ceiling. Positions are the stand-offs (NED m) the vehicle flies to before
# each push; the push goes up along the end-effector axis from there.
points:
  - {name: facet-0, position: [0.0, 0.0, -2.0], yaw_deg: 0.0, force: 20.0, duration: 1.0}
  - {name: facet-1, position: [1.0, 0.0, -2.0], yaw_deg: 0.0, force: 20.0, duration: 1.0}
  - {name: facet-2, position: [1.0, 1.0, -2.0], yaw_deg: 0.0, force: 20.0, duration: 1.0}
  - {name: facet-3, position: [0.0, 1.0, -2.0], yaw_deg: 0.0, force: 20.0, duration: 1.0}
