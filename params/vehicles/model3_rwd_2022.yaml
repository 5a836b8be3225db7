# 2022 Tesla Model 3 RWD: imported by `ev_plant import fastsim` from a FASTSim 3 vehicle file.
# Source file: 2022_Tesla_Model_3_RWD_thrml.yaml
# Source: FASTSim 3.1.0 (PyPI wheel), a bundled vehicle file
# Licence of the source data: Apache License 2.0, Copyright 2020 Alliance for Energy Innovation, LLC (NREL FASTSim); text in params/vehicles/LICENSE-FASTSim and NOTICE-FASTSim
# Model year: 2022
# Each value's comment says where it came from: a FASTSim field, a formula over fields (docs/model.md,
# "Imported vehicles"), or a default that a flag of `ev_plant import fastsim` changes.
/**:
  ros__parameters:
    vehicle:
      # FASTSim `mass_kilograms`
      mass_kg: 1752.0
      # FASTSim `chassis.frontal_area_square_meters`
      frontal_area_m2: 2.22
      # FASTSim `chassis.drag_coef`
      drag_coefficient: 0.23
      # default: FASTSim's standard air, 1.2 kg/m³ (--air-density-kg-m3)
      air_density_kg_m3: 1.2
      # derived: 1 + (num_wheels·J)/(r²·M) from FASTSim `chassis.num_wheels` × `chassis.wheel_inertia_kilogram_square_meters` (the wheels' inertia as FASTSim adds it)
      rotary_inertia_factor: 1.0166448866945703
      # FASTSim `chassis.wheel_radius_meters`
      wheel_radius_m: 0.33435
      # derived: the top motor speed (12000 rpm) at the top speed (150 km/h); FASTSim has no ratio (--max-motor-speed-rpm, --top-speed-kmh)
      gear_ratio: 10.083758435786374
      # FASTSim `pt_type.BatteryElectricVehicle.transmission.eff_interp`
      transmission_efficiency: 0.98
      # FASTSim `chassis.wheel_fric_coef`
      adhesion_coefficient: 0.7
      # FASTSim `chassis.wheel_rr_coef`
      rolling_resistance_c0: 0.007
      # constant C_rr, as FASTSim's (eq. 5's speed term made negligible)
      rolling_resistance_speed_ref_kmh: 1000000000000.0
    road:
      # flat (a cycle's grade column adds to it)
      grade_deg: 0.0
    motor:
      # default: FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts` at a third of the top motor speed (FASTSim has no torque; --peak-torque-nm)
      max_torque_nm: 570.5704709844448
      # not used with the map: the map's value at full power
      efficiency: 0.93
      # not used with the map: the map is the whole drive
      inverter_efficiency: 1.0
      # derived: max_torque_nm to the base speed (4000 rpm), then FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts` constant, zero above the top motor speed
      torque_curve_rpm: [0.0, 3999.9999999999995, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0, 5250.0, 5500.0, 5750.0, 6000.0, 6250.0, 6500.0, 6750.0, 7000.0, 7250.0, 7500.0, 7750.0, 8000.0, 8250.0, 8500.0, 8750.0, 9000.0, 9250.0, 9500.0, 9750.0, 10000.0, 10250.0, 10500.0, 10750.0, 11000.0, 11250.0, 11500.0, 11750.0, 12000.0]
      # derived: as motor.torque_curve_rpm
      torque_curve_nm: [570.5704709844448, 570.5704709844448, 570.5704709844448, 537.0075021030069, 507.1737519861731, 480.48039661847986, 456.4563767875558, 434.7203588452913, 414.9603425341417, 396.9185885109181, 380.3803139896298, 365.1651014300447, 351.1202898365814, 338.1158346574488, 326.0402691339685, 314.7975012327971, 304.3042511917039, 294.48798502422954, 285.2852354922224, 276.64022835609444, 268.50375105150346, 260.8322153071748, 253.58687599308655, 246.73317664192206, 240.24019830923993, 234.08019322438759, 228.2281883937779, 222.66164721344188, 217.36017942264564, 212.30529152909577, 207.48017126707086, 202.86950079446927, 198.45929425545904, 194.236756079811, 190.1901569948149]
      efficiency_map:
        # FASTSim's motor efficiency, over shaft power
        kind: power
        # derived: FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`'s power fractions × FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts`, from 0 (docs/model.md, "Imported vehicles")
        power_w: [0.0, 4780.0, 9560.0, 14340.0, 19120.0, 23900.0, 47800.0, 95600.0, 143400.0, 191200.0, 239000.00000000003]
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`
        eta: [0.84, 0.86, 0.88, 0.9, 0.91, 0.92, 0.9400000000000001, 0.95, 0.95, 0.9400000000000001, 0.93]
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`'s strategy LeftNearest
        interpolation: step
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved` at power fraction 0: FASTSim 3.1 reads a regenerated power's negative fraction as 0 on a map from 0
        eta_generating: [0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84, 0.84]
    brakes:
      # FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts`: FASTSim's regen is bounded by the motor's power only
      max_regen_power_w: 239000.0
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
      cell_capacity_ah: 2.5
      # derived: cells_series × cells_parallel
      cells_total: 6000
      # derived: --pack-voltage-v (360 V) over the cell's 3.6 V, rounded
      cells_series: 100
      # derived: FASTSim's energy over (nominal_voltage_v × 2.5 Ah), rounded
      cells_parallel: 60
      # derived: cells_series × 3.6 V (FASTSim has no pack voltage)
      nominal_voltage_v: 360.0
      # derived: cells_parallel × cell_capacity_ah
      nominal_capacity_ah: 150.0
      # derived: FASTSim `pt_type.BatteryElectricVehicle.res.max_soc` − FASTSim `pt_type.BatteryElectricVehicle.res.min_soc`
      usable_fraction: 0.9299999999999999
      # the safari vehicle's (FASTSim has no cell dynamics)
      current_filter_tau_s: 30.0
      # default: the middle of the SOC window (regen is available, as at a label test's start)
      soc_initial: 0.515
      # FASTSim `pt_type.BatteryElectricVehicle.res.min_soc`
      soc_min: 0.05
      # FASTSim `pt_type.BatteryElectricVehicle.res.max_soc`
      soc_max: 0.98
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
#   hvac: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)
#   cabin: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)
#   pt_type.BatteryElectricVehicle.res.thrml: a thermal model (not imported; ev_plant has only a battery's, battery.thermal.*)
#   pt_type.BatteryElectricVehicle.res.pwr_out_max_watts = 201227.4239
#   pt_type.BatteryElectricVehicle.res.eff_interp.Constant = 0.9848857801796105
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.grid: a table
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.values.v = 1
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.values.dim: a table
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.data.values.data: a table
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.strategy = LeftNearest
#   pt_type.BatteryElectricVehicle.em.eff_interp_at_max_input.extrapolate = Error
#   chassis.cg_height_meters = -0.53
#   chassis.drive_type = RWD
#   chassis.drive_axle_weight_frac = 0.59
#   chassis.wheel_base_meters = 2.87528
