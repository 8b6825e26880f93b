# fullcar_sim: the in-wheel-motor car (30 kg, rigid) with semi-active skyhook dampers.
# Use it on top of fullcar.yaml.  The gains and bounds are ASSUMPTIONS (doc/parameters.md
# "Parameter sources"): the schema's defaults, repeated here to be seen.
/**:
  ros__parameters:
    motor_mass: 30.0  # [kg] as in in_wheel_motor.yaml
    motor_axles: 'all'
    suspension_control: 'skyhook'
    skyhook_damping: 4000.0  # [N s/m]
    damping_min_front: 1500.0  # [N s/m]
    damping_max_front: 6000.0  # [N s/m]
    damping_min_rear: 1100.0  # [N s/m]
    damping_max_rear: 4500.0  # [N s/m]
    actuator_time_constant: 0.01  # [s] ASSUMPTION: a continuously variable damper's ~10 ms
