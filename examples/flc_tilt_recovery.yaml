# The paper's T-S fuzzy controller (Section IV, rule outputs placed by k = [-10, -0.5, -35, -1.5])
# recovering from a 0.01 rad tilt on flat ground; the FLC's own ranges m_j are the paper's.
#   twmr-drake run examples/flc_tilt_recovery.yaml
name: flc_tilt_recovery
description: "FLC, flat, from theta = 0.01 rad"
duration: 15.0
initial_state: [0.0, 0.0, 0.01, 0.0]          # [x m, xdot m/s, theta rad, thetadot rad/s]
controller: !Fuzzy {gains: [-10.0, -0.5, -35.0, -1.5], ranges: [0.5, 0.35, 0.5235987755982988, 0.2]}
reference: !Regulation {position: 0.0}
