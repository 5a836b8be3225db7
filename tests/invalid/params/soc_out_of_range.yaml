# The paper's converted safari vehicle, in the ROS 2 parameter-file shape. `/**` applies the
# parameters to every node that reads this file (vehicle_plant, driver_model, ev_plant simulate).
#
# Every value the paper publishes is the paper's, value for value: "Table 1" (simulation
# parameters of the converted vehicle), "Table 2" (the Li-ion cell), "eq. N" and "§2.5" (pack,
# range) name where it stands. "derived" = computed from paper values (the formula is given);
# "assumed" = the paper does not publish it, a value chosen here (the motor's torque–speed table
# and its 30 kW peak power, the battery filter constant, the full-battery limit, the driver gains).
# The vehicle as built (the 3.5:1 ratio the text says was fitted): params/safari_as_built.yaml.
# Units are in every key name.
/**:
  ros__parameters:
    vehicle:
      mass_kg: 1400.0                   # kg, Table 1 (vehicle weight)
      frontal_area_m2: 2.0              # m², Table 1
      drag_coefficient: 0.35            # -, Table 1
      air_density_kg_m3: 1.22           # kg/m³, Table 1 (its eq. 3 drops it; used here)
      rotary_inertia_factor: 1.15       # δ, -, Table 1
      wheel_radius_m: 0.381             # m, Table 1
      gear_ratio: 4.88                  # -, Table 1 (the model's ratio; the built vehicle has 3.5)
      transmission_efficiency: 0.85     # η_T, -, Table 1
      adhesion_coefficient: 0.85        # φ, -, Table 1
      rolling_resistance_c0: 0.01       # -, eq. 5
      rolling_resistance_speed_ref_kmh: 100.0  # km/h, eq. 5
    road:
      grade_deg: 0.0                    # deg, Table 1 (slope angle; a cycle's grade column adds to it)
    motor:
      max_torque_nm: 180.0              # N·m, Table 1 (max torque)
      efficiency: 0.97                  # η_M, -, Table 1 (constant, motoring and generating alike)
      inverter_efficiency: 0.98         # η_I, -, Table 1 (constant)
      # Torque–speed envelope: ASSUMED (the manufacturer curve is not published): 180 N·m flat
      # to the 30 kW base speed (1591.5 rpm), 30 kW constant power above, zero above 6000 rpm.
      torque_curve_rpm: [0.0, 1591.55, 1750.0, 2000.0, 2250.0, 2500.0, 2750.0, 3000.0, 3250.0, 3500.0, 3750.0, 4000.0, 4250.0, 4500.0, 4750.0, 5000.0, 5250.0, 5500.0, 5750.0, 6000.0]
      torque_curve_nm: [180.0, 180.0, 163.702, 143.239, 127.324, 114.592, 104.174, 95.493, 88.147, 81.851, 76.394, 71.62, 67.407, 63.662, 60.311, 57.296, 54.567, 52.087, 49.822, 47.746]
    brakes:
      max_regen_power_w: 3000.0         # W at the motor shaft, Table 1
    auxiliary:
      power_w: 300.0                    # W, Table 1
    battery:
      cell_e0_v: 3.366                  # V, Table 2 (V_oc, the battery constant voltage)
      cell_r0_ohm: 0.01                 # Ω, Table 2 (R0)
      cell_a_v: 0.26422                 # V, Table 2 (A, exponential zone amplitude)
      cell_b_per_ah: 26.5487            # 1/Ah, Table 2 (B)
      cell_k_v_per_ah: 0.0076           # V/Ah, Table 2 (K)
      cell_capacity_ah: 2.5             # Ah, Table 1 (cell nominal capacity)
      cells_total: 2400                 # Table 1 (number of cells)
      cells_series: 30                  # derived: 2400 / 80
      cells_parallel: 80                # derived: 200 Ah / 2.5 Ah (§2.5 / Table 1)
      nominal_voltage_v: 108.0          # V, §2.5 (eq. 20)
      nominal_capacity_ah: 200.0        # Ah, §2.5 (eq. 20)
      usable_fraction: 0.85             # -, §2.5 (eq. 20, the range estimate)
      current_filter_tau_s: 30.0        # s, assumed: battery response time (Simulink generic model default)
      soc_initial: 1.5                 # -, §3 (results): the test drive started at 98 %
      soc_min: 0.13                     # -, assumed: 0.98 − 0.85, so the usable window is eq. 20's 85 %
      soc_max: 1.0                      # -, assumed: regen is cut at a full battery
    driver:
      kp: 2.0                           # 1/s, assumed: tuned here (WLTC within ±2 km/h where power allows)
      kd: 0.1                           # -, assumed: tuned here
      feedforward_gain: 1.0             # -, assumed: tuned here
      derivative_filter_tau_s: 0.1      # s, assumed: tuned here
