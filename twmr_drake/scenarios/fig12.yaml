# Fig. 12: the coupled SMC of refs. [12]-[13] (reconstructed: comparison-controllers.md §3), the
# "paper-like" surface (lambda_theta, lambda_x, alpha) = (10, 1, 1); push at 6 s.
# The paper's disturbance, sized as Fig. 8's push is, by its effect: a 0.1 s force solved for
# 0.15 m of wheel travel under the profile being run (docs/comparison-controllers.md, protocol).
name: fig12
description: "coupled SMC, paper-like surface, flat, push (0.15 m) at 6 s"
duration: 40.0
initial_state: [0.0, 0.0, 0.01, 0.0]
controller: !Smc {surface: paper}
reference: !Regulation {position: 0.0}
push: {start: 6.0, displacement: 0.15, duration: 0.1}
