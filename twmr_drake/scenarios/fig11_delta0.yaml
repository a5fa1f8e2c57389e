# Fig. 11 variant: the FTPC without its zero region (delta = 0): it behaves like the LQR.
# The paper's disturbance, sized as Fig. 8's push is, by its effect: a 0.1 s force solved for
# 0.15 m of wheel travel under the profile being run (docs/comparison-controllers.md, protocol).
name: fig11_delta0
description: "FTPC, no zero region, flat, push (0.15 m) at 15 s"
duration: 30.0
initial_state: [0.0, 0.0, 0.01, 0.0]
controller: !Ftpc {zero_region: 0.0}
reference: !Regulation {position: 0.0}
push: {start: 15.0, displacement: 0.15, duration: 0.1}
