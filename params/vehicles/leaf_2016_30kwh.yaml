# 2016 Nissan Leaf 30 kWh: imported by `ev_plant import fastsim` from a FASTSim 3 vehicle file.
# Source file: 2016_Nissan_Leaf_30_kWh_thrml.yaml
# Source: FASTSim 3.1.0 (PyPI wheel), a bundled vehicle file
# Licence of the source data: Apache License 2.0, Copyright 2020 Alliance for Energy Innovation, LLC (NREL FASTSim); text in params/vehicles/LICENSE-FASTSim and NOTICE-FASTSim
# Model year: 2016
# Each value's comment says where it came from: a FASTSim field, a formula over fields (docs/model.md,
# "Imported vehicles"), or a default that a flag of `ev_plant import fastsim` changes.
/**:
  ros__parameters:
    vehicle:
      # FASTSim `mass_kilograms`
      mass_kg: 1636.03
      # FASTSim `chassis.frontal_area_square_meters`
      frontal_area_m2: 2.755
      # FASTSim `chassis.drag_coef`
      drag_coefficient: 0.315
      # default: FASTSim's standard air, 1.2 kg/m³ (--air-density-kg-m3)
      air_density_kg_m3: 1.2
      # derived: 1 + (num_wheels·J)/(r²·M) from FASTSim `chassis.num_wheels` × `chassis.wheel_inertia_kilogram_square_meters` (the wheels' inertia as FASTSim adds it)
      rotary_inertia_factor: 1.0176501248674217
      # FASTSim `chassis.wheel_radius_meters`
      wheel_radius_m: 0.336
      # derived: the top motor speed (12000 rpm) at the top speed (150 km/h); FASTSim has no ratio (--max-motor-speed-rpm, --top-speed-kmh)
      gear_ratio: 10.133521263419238
      # FASTSim `pt_type.BatteryElectricVehicle.transmission.eff_interp`
      transmission_efficiency: 0.98
      # FASTSim `chassis.wheel_fric_coef`
      adhesion_coefficient: 0.7
      # FASTSim `chassis.wheel_rr_coef`
      rolling_resistance_c0: 0.008
      # constant C_rr, as FASTSim's (eq. 5's speed term made negligible)
      rolling_resistance_speed_ref_kmh: 1000000000000.0
    road:
      # flat (a cycle's grade column adds to it)
      grade_deg: 0.0
    motor:
      # default: FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts` at a third of the top motor speed (FASTSim has no torque; --peak-torque-nm)
      max_torque_nm: 190.98593171027443
      # not used with the map: the map's value at full power
      efficiency: 0.93
      # not used with the map: the map is the whole drive
      inverter_efficiency: 1.0
      # derived: max_torque_nm to the base speed (4000 rpm), then FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts` constant, zero above the top motor speed
      torque_curve_rpm: [0.0, 3999.9999999999995, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0, 5250.0, 5500.0, 5750.0, 6000.0, 6250.0, 6500.0, 6750.0, 7000.0, 7250.0, 7500.0, 7750.0, 8000.0, 8250.0, 8500.0, 8750.0, 9000.0, 9250.0, 9500.0, 9750.0, 10000.0, 10250.0, 10500.0, 10750.0, 11000.0, 11250.0, 11500.0, 11750.0, 12000.0]
      # derived: as motor.torque_curve_rpm
      torque_curve_nm: [190.98593171027443, 190.98593171027443, 190.98593171027443, 179.7514651390818, 169.765272631355, 160.83025828233636, 152.78874536821954, 145.51309082687575, 138.89885942565414, 132.85977858106045, 127.32395447351627, 122.23099629457563, 117.52980412939964, 113.17684842090335, 109.13481812015681, 105.37154852980657, 101.85916357881301, 98.57338410852873, 95.49296585513721, 92.59923961710274, 89.8757325695409, 87.30785449612546, 84.8826363156775, 82.58851100984839, 80.41512914116818, 78.35320275293309, 76.39437268410977, 74.5310953015705, 72.75654541343788, 71.06453272940445, 69.44942971282707, 67.906109052542, 66.42988929053023, 65.01648739073171, 63.66197723675813]
      efficiency_map:
        # FASTSim's motor efficiency, over shaft power
        kind: power
        # derived: FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`'s power fractions × FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts`, from 0 (docs/model.md, "Imported vehicles")
        power_w: [0.0, 1600.0, 3200.0, 4800.0, 6400.0, 8000.0, 16000.0, 32000.0, 48000.0, 64000.0, 80000.00000000001]
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`
        eta: [0.84, 0.86, 0.88, 0.9, 0.91, 0.92, 0.9400000000000001, 0.95, 0.95, 0.9400000000000001, 0.93]
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`'s strategy LeftNearest
        interpolation: step
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved` at power fraction 0: FASTSim 3.1 reads a regenerated power's negative fraction as 0 on a map from 0
        eta_generating: [0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84]
    brakes:
      # FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts`: FASTSim's regen is bounded by the motor's power only
      max_regen_power_w: 80000.0
    auxiliary:
      # FASTSim `pwr_aux_base_watts`
      power_w: 250.0
    battery:
      # the paper's Table 2 cell (FASTSim has no cell model)
      cell_e0_v: 3.366
      # the paper's Table 2 cell
      cell_r0_ohm: 0.01
      # the paper's Table 2 cell
      cell_a_v: 0.26422
      # the paper's Table 2 cell
      cell_b_per_ah: 26.5487
      # the paper's Table 2 cell
      cell_k_v_per_ah: 0.0076
      # derived: FASTSim `pt_type.BatteryElectricVehicle.res.energy_capacity_joules` over nominal_voltage_v × cells_parallel (the paper's 2.5 Ah cell, scaled so that the pack holds FASTSim's energy)
      cell_capacity_ah: 2.525252525252525
      # derived: cells_series × cells_parallel
      cells_total: 3300
      # derived: --pack-voltage-v (360 V) over the cell's 3.6 V, rounded
      cells_series: 100
      # derived: FASTSim's energy over (nominal_voltage_v × 2.5 Ah), rounded
      cells_parallel: 33
      # derived: cells_series × 3.6 V (FASTSim has no pack voltage)
      nominal_voltage_v: 360.0
      # derived: cells_parallel × cell_capacity_ah
      nominal_capacity_ah: 83.33333333333333
      # derived: FASTSim `pt_type.BatteryElectricVehicle.res.max_soc` − FASTSim `pt_type.BatteryElectricVehicle.res.min_soc`
      usable_fraction: 0.8999999999999999
      # the safari vehicle's (FASTSim has no cell dynamics)
      current_filter_tau_s: 30.0
      # default: the middle of the SOC window (regen is available, as at a label test's start)
      soc_initial: 0.5
      # FASTSim `pt_type.BatteryElectricVehicle.res.min_soc`
      soc_min: 0.05
      # FASTSim `pt_type.BatteryElectricVehicle.res.max_soc`
      soc_max: 0.95
    driver:
      # the safari vehicle's driver
      kp: 2.0
      # the safari vehicle's driver
      kd: 0.1
      # the safari vehicle's driver
      feedforward_gain: 1.0
      # the safari vehicle's driver
      derivative_filter_tau_s: 0.1
# Not represented by ev_plant (read, listed here, not used): 15 fields
#   cabin: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)
#   hvac: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)
#   pt_type.BatteryElectricVehicle.res.thrml: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)
#   pt_type.BatteryElectricVehicle.res.pwr_out_max_watts = 86000.0
#   pt_type.BatteryElectricVehicle.res.eff_interp.Constant = 0.9848857801796105
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.grid: a table
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.values.v = 1
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.values.dim: a table
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.values.data: a table
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.strategy = LeftNearest
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.extrapolate = Error
#   chassis.cg_height_meters = 0.53
#   chassis.drive_type = FWD
#   chassis.drive_axle_weight_frac = 0.59
#   chassis.wheel_base_meters = 2.6
