# Fig. 11: the FTPC of ref. [4] (reconstructed: comparison-controllers.md §2) with its zero region
# delta = 0.1 m on the position input; push at 15 s as for Fig. 8.  fig11_delta0 is the variant
# without the zero region.
# The paper's disturbance, sized as Fig. 8's push is, by its effect: a 0.1 s force solved for
# 0.15 m of wheel travel under the profile being run (docs/comparison-controllers.md, protocol).
name: fig11
description: "FTPC (Mamdani 7x7 outer map, linear inner loop), zero region 0.1 m, flat, push (0.15 m) at 15 s"
duration: 30.0
initial_state: [0.0, 0.0, 0.01, 0.0]
controller: !Ftpc {zero_region: 0.1}
reference: !Regulation {position: 0.0}
push: {start: 15.0, displacement: 0.15, duration: 0.1}
