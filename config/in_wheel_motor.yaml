# fullcar_sim: the in-wheel-motor car.  Use it on top of fullcar.yaml:
#   --params-file config/fullcar.yaml --params-file config/in_wheel_motor.yaml
# (alone it works too: every other value then comes from the schema defaults,
# which equal fullcar.yaml).
/**:
  ros__parameters:
    # ASSUMPTION: 30 kg per wheel, inside the 25-40 kg of production in-wheel
    # motors (doc/parameters.md "Parameter sources"), on all four wheels.
    motor_mass: 30.0  # [kg]
    motor_axles: 'all'
