name: flc_synth_roa
description: FLC found by twmr-drake synthesize --objective roa
duration: 8.0
slope_deg: 0.0
initial_state: [0.0, 0.0, 0.0, 0.0]
controller: !Fuzzy
  gains: [-10.0, -0.5, -35.0, -1.5]
  ranges: [0.9765738146574555, 0.533849486353836, 0.7812467203945633, 4.707845035802248]
  output_parameters: [31.250048555486075, 25.720223686433897, 27.419440802644672,
    18.518646926392833, 1.103246315102588, -3.422481011976842, -2.989983228833921,
    -10.361962411059437]
reference: !Regulation
  position: 0.0
controller_period: 0.01
torque_limit: 17.8464
computation_delay: false
fall_angle_deg: 80.0
plant:
  params:
    wheel_mass: 1.551
    pendulum_mass: 1.6
    wheel_inertia: 0.005
    pendulum_inertia: 0.027
    wheel_radius: 0.08
    com_distance: 0.13
    gravity: 9.81
    reflected_rotor_inertia: 0.0
  drive_resistance:
    viscous: 0.0
    coulomb: 0.0
    regularization: 0.01
    stiction: 0.0
    stribeck_velocity: 0.05
  rolling_resistance:
    viscous: 0.0
    coulomb: 0.0
    regularization: 0.01
    stiction: 0.0
    stribeck_velocity: 0.05
seed: 0
