# fullcar_sim: the in-wheel-motor car with each motor hung on a dynamic-damper
# mount (the seed paper's figure 3; Bridgestone's Dynamic-Damping In-Wheel
# Motor, Nagaya, Wakao and Abe, JSAE Review 24, 2003).  Use it on top of
# fullcar.yaml:
#   --params-file config/fullcar.yaml --params-file config/in_wheel_motor_damped.yaml
/**:
  ros__parameters:
    # ASSUMPTION: 30 kg per wheel on all four wheels, as in in_wheel_motor.yaml.
    motor_mass: 30.0  # [kg]
    motor_axles: 'all'
    motor_mount: 'dynamic_damper'
    # ASSUMPTION: Den Hartog's rule for a damped absorber of this car's wheel hop
    # (primary: the wheel without its motor on its spring and tire), as printed by
    #   fullcar-sim mount-tuning --params-file config/in_wheel_motor_damped.yaml
    # The rule minimises the wheel's displacement response, not the dynamic tire load.
    motor_mount_stiffness_front: 51636.0  # [N/m]
    motor_mount_stiffness_rear: 48804.0  # [N/m]
    motor_mount_damping_front: 865.8  # [N s/m]
    motor_mount_damping_rear: 855.6  # [N s/m]
