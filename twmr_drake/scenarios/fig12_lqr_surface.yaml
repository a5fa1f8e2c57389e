# Fig. 12 variant: the same SMC with its surface taken from the normalized LQR gain (k / k4).
# The paper's disturbance, sized as Fig. 8's push is, by its effect: a 0.1 s force solved for
# 0.15 m of wheel travel under the profile being run (docs/comparison-controllers.md, protocol).
name: fig12_lqr_surface
description: "coupled SMC, LQR surface, flat, push (0.15 m) at 6 s"
duration: 40.0
initial_state: [0.0, 0.0, 0.01, 0.0]
controller: !Smc {surface: lqr}
reference: !Regulation {position: 0.0}
push: {start: 6.0, displacement: 0.15, duration: 0.1}
