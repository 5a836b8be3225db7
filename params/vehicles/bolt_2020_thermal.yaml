# 2020 Chevrolet Bolt EV with FASTSim's cabin, HVAC and pack thermal model: bolt_2020 (imported by
# `ev_plant import fastsim`) with the thermal groups mapped by `benches/fastsim_thermal.py --write-params`.
# Source file: 2020_Chevrolet_Bolt_EV_thrml.yaml
# Source: FASTSim 3.1.0 (PyPI wheel), a bundled vehicle file
# Licence of the source data: Apache License 2.0, Copyright 2020 Alliance for Energy Innovation, LLC (NREL FASTSim); text in params/vehicles/LICENSE-FASTSim and NOTICE-FASTSim
# Model year: 2020
# Each value's comment says where it came from: a FASTSim field, a formula over fields (docs/model.md,
# "Imported vehicles"), or a default that a flag of `ev_plant import fastsim` changes.
/**:
  ros__parameters:
    vehicle:
      # FASTSim `mass_kilograms`
      mass_kg: 1626.129
      # FASTSim `chassis.frontal_area_square_meters`
      frontal_area_m2: 2.396898
      # FASTSim `chassis.drag_coef`
      drag_coefficient: 0.309
      # default: FASTSim's standard air, 1.2 kg/m³ (--air-density-kg-m3)
      air_density_kg_m3: 1.2
      # derived: 1 + (num_wheels·J)/(r²·M) from FASTSim `chassis.num_wheels` × `chassis.wheel_inertia_kilogram_square_meters` (the wheels' inertia as FASTSim adds it)
      rotary_inertia_factor: 1.0191682548086605
      # FASTSim `chassis.wheel_radius_meters`
      wheel_radius_m: 0.3234
      # derived: the top motor speed (12000 rpm) at the top speed (150 km/h); FASTSim has no ratio (--max-motor-speed-rpm, --top-speed-kmh)
      gear_ratio: 9.753514216041017
      # FASTSim `pt_type.BatteryElectricVehicle.transmission.eff_interp`
      transmission_efficiency: 0.98
      # FASTSim `chassis.wheel_fric_coef`
      adhesion_coefficient: 0.7
      # FASTSim `chassis.wheel_rr_coef`
      rolling_resistance_c0: 0.007767205248456686
      # constant C_rr, as FASTSim's (eq. 5's speed term made negligible)
      rolling_resistance_speed_ref_kmh: 1000000000000.0
    road:
      # flat (a cycle's grade column adds to it)
      grade_deg: 0.0
    environment:
      # FASTSim's standard air, 22 °C (a run sets its own)
      ambient_temperature_c: 22.0
    motor:
      # default: FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts` at a third of the top motor speed (FASTSim has no torque; --peak-torque-nm)
      max_torque_nm: 356.04546112045125
      # not used with the map: the map's value at full power
      efficiency: 0.9668753265851735
      # not used with the map: the map is the whole drive
      inverter_efficiency: 1.0
      # derived: max_torque_nm to the base speed (4000 rpm), then FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts` constant, zero above the top motor speed
      torque_curve_rpm: [0.0, 3999.9999999999995, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0, 5250.0, 5500.0, 5750.0, 6000.0, 6250.0, 6500.0, 6750.0, 7000.0, 7250.0, 7500.0, 7750.0, 8000.0, 8250.0, 8500.0, 8750.0, 9000.0, 9250.0, 9500.0, 9750.0, 10000.0, 10250.0, 10500.0, 10750.0, 11000.0, 11250.0, 11500.0, 11750.0, 12000.0]
      # derived: as motor.torque_curve_rpm
      torque_curve_nm: [356.04546112045125, 356.04546112045125, 356.04546112045125, 335.1016104663071, 316.48485432928993, 299.82775673301154, 284.83636889636097, 271.27273228224857, 258.9421535421464, 247.68379904031386, 237.3636407469675, 227.8690951170888, 219.1048991510469, 210.98990288619333, 203.45454921168644, 196.43887510093862, 189.890912597574, 183.76539928797482, 178.02273056022563, 172.6281023614309, 167.55080523315354, 162.76363936934914, 158.24242716464497, 153.96560480884378, 149.91387836650577, 146.0699327673646, 142.41818444818048, 138.94457019334683, 135.63636614112428, 132.48203204481908, 129.4710767710732, 126.593941731716, 123.84189952015693, 121.20696548781318, 118.68182037348375]
      efficiency_map:
        # FASTSim's motor efficiency, over shaft power
        kind: power
        # derived: FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`'s power fractions × FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts`, from 0 (docs/model.md, "Imported vehicles")
        power_w: [0.0, 2982.7994799999997, 5965.598959999999, 8948.398439999999, 11931.197919999999, 14913.9974, 29827.9948, 59655.9896, 89483.98439999999, 119311.9792, 149139.974]
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`
        eta: [0.8736113907685258, 0.894336709838892, 0.9150620289092581, 0.9357873479796243, 0.9461500075148074, 0.9565126670499905, 0.9772379861203567, 0.9876006456555396, 0.9876006456555396, 0.9772379861203567, 0.9668753265851735]
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved`'s strategy Linear
        interpolation: linear
        # FASTSim `pt_type.BatteryElectricVehicle.em.eff_interp_achieved` at power fraction 0: FASTSim 3.1 reads a regenerated power's negative fraction as 0 on a map from 0
        eta_generating: [0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258, 0.8736113907685258]
    brakes:
      # FASTSim `pt_type.BatteryElectricVehicle.em.pwr_out_max_watts`: FASTSim's regen is bounded by the motor's power only
      max_regen_power_w: 149139.974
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
      cell_capacity_ah: 2.5114155251141552
      # derived: cells_series × cells_parallel
      cells_total: 7300
      # derived: --pack-voltage-v (360 V) over the cell's 3.6 V, rounded
      cells_series: 100
      # derived: FASTSim's energy over (nominal_voltage_v × 2.5 Ah), rounded
      cells_parallel: 73
      # derived: cells_series × 3.6 V (FASTSim has no pack voltage)
      nominal_voltage_v: 360.0
      # derived: cells_parallel × cell_capacity_ah
      nominal_capacity_ah: 183.33333333333334
      # derived: FASTSim `pt_type.BatteryElectricVehicle.res.max_soc` − FASTSim `pt_type.BatteryElectricVehicle.res.min_soc`
      usable_fraction: 1.0
      # the safari vehicle's (FASTSim has no cell dynamics)
      current_filter_tau_s: 30.0
      # default: the middle of the SOC window (regen is available, as at a label test's start)
      soc_initial: 0.5
      # FASTSim `pt_type.BatteryElectricVehicle.res.min_soc`
      soc_min: 0.0
      # FASTSim `pt_type.BatteryElectricVehicle.res.max_soc`
      soc_max: 1.0
      thermal:
        # FASTSim `pt_type.BatteryElectricVehicle.res.thrml.RESLumpedThermal`
        model: lumped
        # derived: cells_total (7300) over FASTSim `res.thrml.conductance_to_amb_watts_per_kelvin` (58.285 W/K), per cell
        cell_thermal_resistance_k_per_w: 125.24696283658629
        # derived: FASTSim `res.thrml.heat_capacitance_joules_per_kelvin` over its conductance to the ambient
        time_constant_s: 3320.281571702664
        conditioning:
          # FASTSim `hvac.LumpedCabinAndRES` acts on the pack
          model: active
          # FASTSim `hvac.te_set_res_kelvin` in °C
          set_point_c: 22.0
          # FASTSim `hvac.te_deadband_res_kelvin`
          deadband_k: 15.0
          # FASTSim `hvac.p_res_watts_per_kelvin`
          proportional_gain_w_per_k: 7.776638335865715
          # FASTSim `hvac.i_res`
          integral_gain_w_per_k_s: 1.014641941728727
          # FASTSim `hvac.pwr_i_max_res_watts`
          integral_max_w: 15000.0
          # FASTSim `hvac.pwr_thrml_max_watts`
          max_thermal_power_w: 15000.0
          # FASTSim `hvac.pwr_aux_for_hvac_res_max_watts`
          max_electrical_power_w: 5000.0
          # FASTSim `hvac.res_heat_source`: ResistanceHeater
          heating: resistive
          # not used with a resistive heater
          heating_cop: 1.0
          # FASTSim `hvac.frac_of_ideal_cop` (0.1673) x the ideal COP at the set point against 35 °C, T_set/(35 °C - T_set) (FASTSim's varies with the temperatures)
          cooling_cop: 3.7982360253683938
    driver:
      # the safari vehicle's driver
      kp: 2.0
      # the safari vehicle's driver
      kd: 0.1
      # the safari vehicle's driver
      feedforward_gain: 1.0
      # the safari vehicle's driver
      derivative_filter_tau_s: 0.1
    cabin:
      # FASTSim `cabin.LumpedCabin`
      model: lumped
      # FASTSim `cabin.heat_capacitance_joules_per_kelvin`
      heat_capacity_j_per_k: 74366.53201351284
      # derived: FASTSim's cabin conductance averaged over UDDS's time: its 10.07 m² (`length_meters` x `width_meters`), `cab_shell_htc_to_amb` in series with its flat-plate film at the cycle's speed, or with `cab_htc_to_amb_stop` at a stop (142.2 W/K)
      conductance_w_per_k: 101.94148748538333
      # FASTSim's cycle carries no solar load here
      solar_load_w: 0.0
      hvac:
        # FASTSim `hvac.LumpedCabinAndRES` acts on the cabin
        model: active
        # FASTSim `hvac.te_set_cab_kelvin` in °C
        set_point_c: 22.0
        # FASTSim `hvac.te_deadband_cab_kelvin`
        deadband_k: 0.5
        # FASTSim `hvac.p_cabin_watts_per_kelvin`
        proportional_gain_w_per_k: 881.6321317014631
        # FASTSim `hvac.i_cabin`
        integral_gain_w_per_k_s: 34.0671708520381
        # FASTSim `hvac.pwr_i_max_cabin_watts`
        integral_max_w: 15000.0
        # FASTSim `hvac.pwr_thrml_max_watts`
        max_thermal_power_w: 15000.0
        # FASTSim `hvac.pwr_aux_for_hvac_cab_max_watts`
        max_electrical_power_w: 5000.0
        # FASTSim `hvac.cabin_heat_source`: ResistanceHeater
        heating: resistive
        # not used with a resistive heater
        heating_cop: 1.0
        # FASTSim `hvac.frac_of_ideal_cop` (0.1673) x the ideal COP at the set point against 35 °C, T_set/(35 °C - T_set) (FASTSim's varies with the temperatures)
        cooling_cop: 3.7982360253683938
# Not represented by ev_plant (read, listed here, not used): 11 fields
#   pt_type.BatteryElectricVehicle.res.pwr_out_max_watts = 165000.0
#   pt_type.BatteryElectricVehicle.res.eff_interp.CRateTemperature.data.grid: a table
#   pt_type.BatteryElectricVehicle.res.eff_interp.CRateTemperature.data.values.v = 1
#   pt_type.BatteryElectricVehicle.res.eff_interp.CRateTemperature.data.values.dim: a table
#   pt_type.BatteryElectricVehicle.res.eff_interp.CRateTemperature.data.values.data: a table
#   pt_type.BatteryElectricVehicle.res.eff_interp.CRateTemperature.strategy = Linear
#   pt_type.BatteryElectricVehicle.res.eff_interp.CRateTemperature.extrapolate = Clamp
#   chassis.cg_height_meters = 0.53
#   chassis.drive_type = FWD
#   chassis.drive_axle_weight_frac = 0.59
#   chassis.wheel_base_meters = 2.60096
# Not mapped from FASTSim's thermal groups: the HVAC's derivative gains (d_cabin, d_res), the pack's
# conductance to the cabin (conductance_to_cab_watts_per_kelvin), the battery efficiency's temperature
# dependence (eff_interp over temperature); docs/model.md, "Cabin and climate control".
