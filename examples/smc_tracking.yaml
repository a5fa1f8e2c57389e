# The coupled sliding-mode controller (reconstructed: docs/comparison-controllers.md) following the
# modified reference (15) to x_d = 0.5 m at 0.1 m/s: ramp up for 1 s, cruise, ramp down by 5.5 s.
#   twmr-drake run examples/smc_tracking.yaml
name: smc_tracking
description: "SMC, flat, modified reference (15), x_d = 0.5 m"
duration: 20.0
initial_state: [0.0, 0.0, 0.0, 0.0]
controller: !Smc {surface: paper, lambda_theta: 10.0, lambda_x: 1.0, alpha: 1.0}
reference: !ModifiedTrajectory {ramp_up_end: 1.0, cruise_end: 4.5, ramp_down_end: 5.5, stop_time: 8.0, max_velocity: 0.1, setpoint: 0.5, period: 0.01}
