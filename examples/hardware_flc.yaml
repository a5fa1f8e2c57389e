# The FLC with the doubled gains 2k under the hardware profile (encoder, IMU, estimator, motor
# limits, friction, backlash): run it with --profile hardware; the seed picks the sensor noise.
# The command is also limited to 1.5 N*m and applied one sample late (computation delay).
#   twmr-drake run examples/hardware_flc.yaml --profile hardware --seed 3
name: hardware_flc
description: "FLC 2k under the hardware profile, 1.5 N*m limit, one-sample delay, push 2 N at 3 s"
duration: 10.0
initial_state: [0.0, 0.0, 0.01, 0.0]
controller: !Fuzzy {gains: [-20.0, -1.0, -70.0, -3.0]}
reference: !Regulation {position: 0.0}
torque_limit: 1.5                              # |u| <= 1.5 N*m
computation_delay: true
push: {start: 3.0, force: 2.0, duration: 0.1}   # 2 N for 0.1 s, rightward
seed: 1
