# The adapter's own keys and a few of the vehicle's, in one node section.
/autoware_interface:
  ros__parameters:
    input: actuation
    command_timeout_s: 0.25
    timeout_brake: 0.5
    vehicle_model_type: DELAY_STEER_ACC_GEARED
    acc_time_delay: 0.2
    steer_lim: 0.5
    initial_gear: drive
    vehicle:
      mass_kg: 1500.0
    battery:
      soc_initial: 0.6
