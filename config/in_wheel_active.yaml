# fullcar_sim: the in-wheel-motor car (30 kg, rigid) with an active skyhook actuator
# beside each passive spring and damper.  Use it on top of fullcar.yaml.  The gain and
# limit are ASSUMPTIONS (doc/parameters.md "Parameter sources").
/**:
  ros__parameters:
    motor_mass: 30.0  # [kg] as in in_wheel_motor.yaml
    motor_axles: 'all'
    suspension_control: 'active_skyhook'
    skyhook_damping: 4000.0  # [N s/m]
    actuator_force_limit: 3000.0  # [N]
    actuator_time_constant: 0.01  # [s] ASSUMPTION: an actuator's ~10 ms
