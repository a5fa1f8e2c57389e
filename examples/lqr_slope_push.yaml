# An LQR (designed by Drake from Q = diag(100, 0.1, 900, 1), R = 1 on the slope's operating point)
# balancing on a 3 deg slope, theta_r and tau_s from (11)-(12) (left null), pushed at 2 s by a
# 0.1 s force that is solved for 0.05 m of wheel travel (the effective NAME.yaml records the force).
#   twmr-drake run examples/lqr_slope_push.yaml
name: lqr_slope_push
description: "LQR, slope 3 deg, push solved for 0.05 m at 2 s"
duration: 10.0
slope_deg: 3.0
initial_state: [0.0, 0.0, 0.0635, 0.0]         # at theta_e of (11) for 3 deg
controller: !Linear {q: [100.0, 0.1, 900.0, 1.0], r: 1.0}
reference: !Regulation {position: 0.0}
push: {start: 2.0, displacement: 0.05, duration: 0.1}
