# fullcar_sim: the in-wheel-motor car (30 kg, rigid) with the LQR active suspension: an
# actuator beside each passive spring and damper, full-state feedback (doc/study.md,
# "The LQR active suspension").  Use it on top of fullcar.yaml.  The weights were chosen
# in the frequency domain (fullcar-sim frf) to win back the rigid motors' road-holding
# penalty at no loss of comfort against the standard car; the limit and the lag are
# ASSUMPTIONS, as for in_wheel_active.yaml (doc/parameters.md "Parameter sources").
/**:
  ros__parameters:
    motor_mass: 30.0  # [kg] as in in_wheel_motor.yaml
    motor_axles: 'all'
    suspension_control: 'lqr'
    lqr_weight_comfort: 1.0  # [s^4/m^2]
    lqr_weight_road_holding: 3.0e-06  # [1/N^2]
    lqr_weight_travel: 10000.0  # [1/m^2]
    lqr_weight_force: 3.0e-07  # [1/N^2]
    actuator_force_limit: 3000.0  # [N]
    actuator_time_constant: 0.01  # [s] ASSUMPTION: an actuator's ~10 ms
    # The design commands through the lag: its fastest closed-loop mode (about
    # 390 rad/s) needs 1557 Hz of physics rate (the stability check says so).
    physics_rate: 2000  # [Hz]
