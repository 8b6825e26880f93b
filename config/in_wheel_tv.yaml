# fullcar_sim: the in-wheel-motor car (30 kg, rigid) with torque vectoring.
# Use it on top of fullcar.yaml.  The limits and the reference are ASSUMPTIONS
# (doc/parameters.md "Parameter sources"): the schema's defaults, repeated here
# to be seen.  Torque vectoring acts only where the speed is free (the handling
# tests); on a straight ride run this is the in_wheel car.
/**:
  ros__parameters:
    motor_mass: 30.0  # [kg] as in in_wheel_motor.yaml
    motor_axles: 'all'
    motor_torque_max: 1000.0  # [N m] each motor
    motor_power_max: 60000.0  # [W] each motor
    torque_control: 'torque_vectoring'
    tv_understeer_ratio: 0.5  # half the car's own understeer gradient
