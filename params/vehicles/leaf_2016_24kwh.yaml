# 2016 Leaf 24 kWh: imported by `ev_plant import fastsim` from a FASTSim 2 vehicle database row.
# Source file: FASTSim_py_veh_db_bev_rows.csv
# Source: FASTSim 2.1.5 (PyPI wheel), fastsim/resources/FASTSim_py_veh_db.csv
# Licence of the source data: Apache License 2.0, Copyright 2020 Alliance for Energy Innovation, LLC (NREL FASTSim); text in params/vehicles/LICENSE-FASTSim and NOTICE-FASTSim
# Model year: 2016
# FASTSim 2 database row: selection 19
# EPA label in the database: val_udds_kwh_per_mile = 0.2675
# EPA label in the database: val_hwy_kwh_per_mile = 0.331
# EPA label in the database: val_comb_kwh_per_mile = 0.296
# EPA label in the database: val_range_miles = 84
# Each value's comment says where it came from: a FASTSim field, a formula over fields (docs/model.md,
# "Imported vehicles"), or a default that a flag of `ev_plant import fastsim` changes.
/**:
  ros__parameters:
    vehicle:
      # FASTSim 2's sum: cargo_kg + glider_kg + comp_mass_multiplier × (trans_kg + ess_max_kwh × ess_kg_per_kwh + ess_base_kg + mc_pe_base_kg + mc_pe_kg_per_kw × mc_max_kw)
      mass_kg: 1612.897
      # FASTSim 2 `frontal_area_m2`
      frontal_area_m2: 2.755
      # FASTSim 2 `drag_coef`
      drag_coefficient: 0.315
      # default: FASTSim's standard air, 1.2 kg/m³ (--air-density-kg-m3)
      air_density_kg_m3: 1.2
      # derived: 1 + (num_wheels·J)/(r²·M) from FASTSim 2 `num_wheels` × `wheel_inertia_kg_m2` (the wheels' inertia as FASTSim adds it)
      rotary_inertia_factor: 1.0179032720544758
      # FASTSim 2 `wheel_radius_m`
      wheel_radius_m: 0.336
      # derived: the top motor speed (12000 rpm) at the top speed (150 km/h); FASTSim has no ratio (--max-motor-speed-rpm, --top-speed-kmh)
      gear_ratio: 10.133521263419238
      # FASTSim 2 `trans_eff`
      transmission_efficiency: 0.98
      # FASTSim 2 `wheel_coef_of_fric`
      adhesion_coefficient: 0.7
      # FASTSim 2 `wheel_rr_coef`
      rolling_resistance_c0: 0.008
      # constant C_rr, as FASTSim's (eq. 5's speed term made negligible)
      rolling_resistance_speed_ref_kmh: 1000000000000.0
    road:
      # flat (a cycle's grade column adds to it)
      grade_deg: 0.0
    motor:
      # default: FASTSim 2 `mc_max_kw` × 1000 at a third of the top motor speed (FASTSim has no torque; --peak-torque-nm)
      max_torque_nm: 190.98593171027443
      # not used with the map: the map's value at full power
      efficiency: 0.9300000000000002
      # not used with the map: the map is the whole drive
      inverter_efficiency: 1.0
      # derived: max_torque_nm to the base speed (4000 rpm), then FASTSim 2 `mc_max_kw` × 1000 constant, zero above the top motor speed
      torque_curve_rpm: [0.0, 3999.9999999999995, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0, 5250.0, 5500.0, 5750.0, 6000.0, 6250.0, 6500.0, 6750.0, 7000.0, 7250.0, 7500.0, 7750.0, 8000.0, 8250.0, 8500.0, 8750.0, 9000.0, 9250.0, 9500.0, 9750.0, 10000.0, 10250.0, 10500.0, 10750.0, 11000.0, 11250.0, 11500.0, 11750.0, 12000.0]
      # derived: as motor.torque_curve_rpm
      torque_curve_nm: [190.98593171027443, 190.98593171027443, 190.98593171027443, 179.7514651390818, 169.765272631355, 160.83025828233636, 152.78874536821954, 145.51309082687575, 138.89885942565414, 132.85977858106045, 127.32395447351627, 122.23099629457563, 117.52980412939964, 113.17684842090335, 109.13481812015681, 105.37154852980657, 101.85916357881301, 98.57338410852873, 95.49296585513721, 92.59923961710274, 89.8757325695409, 87.30785449612546, 84.8826363156775, 82.58851100984839, 80.41512914116818, 78.35320275293309, 76.39437268410977, 74.5310953015705, 72.75654541343788, 71.06453272940445, 69.44942971282707, 67.906109052542, 66.42988929053023, 65.01648739073171, 63.66197723675813]
      efficiency_map:
        # FASTSim's motor efficiency, over shaft power
        kind: power
        # derived: FASTSim 2's default motor map over `mc_pwr_out_perc` (`mc_eff_map` empty: its large/small baselines blended by `mc_max_kw`)'s power fractions × FASTSim 2 `mc_max_kw` × 1000, from 0 (docs/model.md, "Imported vehicles")
        power_w: [0.0, 1600.0, 3200.0, 4800.0, 6400.0, 8000.0, 16000.0, 32000.0, 48000.0, 64000.0, 80000.00000000001]
        # FASTSim 2's default motor map over `mc_pwr_out_perc` (`mc_eff_map` empty: its large/small baselines blended by `mc_max_kw`)
        eta: [0.8399999999999999, 0.8599999999999999, 0.8799999999999999, 0.8999999999999999, 0.9100000000000001, 0.9199999999999999, 0.94, 0.95, 0.95, 0.94, 0.9300000000000002]
        # FASTSim 2's default motor map over `mc_pwr_out_perc` (`mc_eff_map` empty: its large/small baselines blended by `mc_max_kw`)'s strategy Linear
        interpolation: linear
        # the same map both ways, as FASTSim's
        eta_generating: []
    brakes:
      # FASTSim 2 `mc_max_kw` × 1000: FASTSim's regen is bounded by the motor's power only
      max_regen_power_w: 80000.0
    auxiliary:
      # FASTSim 2 `aux_kw` × 1000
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
      # derived: FASTSim 2 `ess_max_kwh` × 3.6 MJ/kWh over nominal_voltage_v × cells_parallel (the paper's 2.5 Ah cell, scaled so that the pack holds FASTSim's energy)
      cell_capacity_ah: 2.4691358024691357
      # derived: cells_series × cells_parallel
      cells_total: 2700
      # derived: --pack-voltage-v (360 V) over the cell's 3.6 V, rounded
      cells_series: 100
      # derived: FASTSim's energy over (nominal_voltage_v × 2.5 Ah), rounded
      cells_parallel: 27
      # derived: cells_series × 3.6 V (FASTSim has no pack voltage)
      nominal_voltage_v: 360.0
      # derived: cells_parallel × cell_capacity_ah
      nominal_capacity_ah: 66.66666666666666
      # derived: FASTSim 2 `max_soc` − FASTSim 2 `min_soc`
      usable_fraction: 0.8999999999999999
      # the safari vehicle's (FASTSim has no cell dynamics)
      current_filter_tau_s: 30.0
      # default: the middle of the SOC window (regen is available, as at a label test's start)
      soc_initial: 0.5
      # FASTSim 2 `min_soc`
      soc_min: 0.05
      # FASTSim 2 `max_soc`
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
# Not represented by ev_plant (read, listed here, not used): 34 fields
#   veh_cg_m = 0.53
#   drive_axle_weight_frac = 0.59
#   wheel_base_m = 2.6
#   fs_max_kw = 0
#   fs_secs_to_peak_pwr = 1
#   fs_kwh = 0
#   fs_kwh_per_kg = 9.89
#   fc_max_kw = 0
#   fc_eff_map = [0.10, 0.12, 0.16, 0.22, 0.28, 0.33, 0.35, 0.36, 0.35, 0.34, 0.32, 0.30]
#   fc_eff_type = SI
#   fc_sec_to_peak_pwr = 6
#   fc_base_kg = 61
#   fc_kw_per_kg = 2.13
#   mc_sec_to_peak_pwr = 3
#   stop_start = FALSE
#   ess_max_kw = 86
#   ess_round_trip_eff = 0.97
#   ess_life_coef_a = 110
#   ess_life_coef_b = -0.6811
#   ess_dischg_to_fc_max_eff_perc = 0
#   ess_chg_to_fc_max_eff_perc = 0
#   max_accel_buffer_mph = 60
#   max_accel_buffer_perc_of_useable_soc = 0.2
#   perc_high_acc_buf = 0
#   mph_fc_on = 1
#   kw_demand_fc_on = 100
#   alt_eff = 1
#   chg_eff = 0.86
#   force_aux_on_fc = FALSE
#   ess_to_fuel_ok_error = 0.005
#   max_regen = 0.98
#   val0_to60_mph = 10
#   min_fc_time_on = 30
#   idle_fc_kw = 0
