# The paper's converted safari vehicle, in the ROS 2 parameter-file shape. `/**` applies the
# parameters to every node that reads this file (vehicle_plant, driver_model, ev_plant simulate).
#
# Sources: "paper" = the study's Table 1 (vehicle), Table 2 (cell model) and §2.5 (pack, range)
# (docs/model.md, "Parameters"); "inferred" = derived from a figure the model must reproduce; "assumed" = not
# published, a typical value for this vehicle class chosen here. Units are in every key name.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1400.0                   # kg, paper (vehicle with driver)
      frontal_area_m2: 2.5              # m², assumed (open-top safari body)
      drag_coefficient: 0.5             # -, assumed (boxy off-road body)
      air_density_kg_m3: 1.22           # kg/m³, paper Table 1 (its eq. 3 drops it; used here)
      rotary_inertia_factor: 1.15       # δ, -, paper
      wheel_radius_m: 0.273             # m, inferred: full accelerator ≈ 1960 N at the wheel
      gear_ratio: 3.5                   # -, paper (the converted vehicle's single ratio)
      transmission_efficiency: 0.85     # η_T, -, inferred: eq. 13 read literally leaves 15 % to friction
      adhesion_coefficient: 0.85        # φ, -, inferred: full brake ≈ 11 700 N = φ·M·g
      rolling_resistance_c0: 0.01       # -, paper eq. 5
      rolling_resistance_speed_ref_kmh: 100.0  # km/h, paper eq. 5
    road:
      grade_deg: 0.0                    # deg, flat road (a cycle's grade column adds to it)
    motor:
      max_torque_nm: 180.0              # N·m, paper (motor's peak torque)
      efficiency: 0.9                   # η_M, -, assumed constant (the paper assumes constants)
      inverter_efficiency: 0.95         # η_I, -, assumed constant
      # Torque–speed envelope: ASSUMED (the manufacturer curve is not published): 180 N·m flat
      # to the 30 kW base speed (1591.5 rpm), 30 kW constant power above, zero above 6000 rpm.
      torque_curve_rpm: [0.0, 1591.55, 1750.0, 2000.0, 2250.0, 2500.0, 2750.0, 3000.0, 3250.0, 3500.0, 3750.0, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0, 5250.0, 5500.0, 5750.0, 6000.0]
      torque_curve_nm: [180.0, 180.0, 163.702, 143.239, 127.324, 114.592, 104.174, 95.493, 88.147, 81.851, 76.394, 71.62, 67.407, 63.662, 60.311, 57.296, 54.567, 52.087, 49.822, 47.746]
    brakes:
      max_regen_power_w: 3000.0         # W at the motor shaft, paper
    auxiliary:
      power_w: 300.0                    # W, paper
    battery:
      cell_e0_v: 3.366                  # V, paper Table 2
      cell_r0_ohm: 0.01                 # Ω, paper Table 2
      cell_a_v: 0.26422                 # V, paper Table 2
      cell_b_per_ah: 26.5487            # 1/Ah, paper Table 2
      cell_k_v_per_ah: 0.0076           # V/Ah, paper Table 2
      cell_capacity_ah: 2.5             # Ah, paper Table 2
      cells_total: 2400                 # paper
      cells_series: 30                  # 108 V pack of 3.6 V cells
      cells_parallel: 80                # 200 Ah / 2.5 Ah
      nominal_voltage_v: 108.0          # V, paper
      nominal_capacity_ah: 200.0        # Ah, paper
      usable_fraction: 0.85             # -, paper §2.5 (range estimate)
      current_filter_tau_s: 30.0        # s, battery response time (Simulink generic model default)
      soc_initial: 0.98                 # -, paper: the test drive started at 98 %
      soc_min: 0.13                     # -, 0.98 − 0.85: the usable window of the range estimate
      soc_max: 1.0                      # -, regen is cut at a full battery
    driver:
      kp: 2.0                           # 1/s, tuned here (WLTC within ±2 km/h where power allows)
      kd: 0.1                           # -, tuned here
      feedforward_gain: 1.0             # -, tuned here
      derivative_filter_tau_s: 0.1      # s, tuned here
