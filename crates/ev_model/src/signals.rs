//! The signal catalog: every quantity a step exposes, with its unit, a one-line description and
//! how it is read from the step. The per-step columns (`simulate --csv`, the Python `Step`,
//! `Plant.step_many`), the FMU's outputs, the ROS `VehicleState` builder and the run traces take
//! their names from here, so a new signal is one row of [`SIGNALS`] (README "Signals").

use crate::model::{Limits, Outputs, Pedals, State};

/// One step as the observer sees it: the state at `t_s` (the end of the step) and the
/// reference at that same time.
#[derive(Debug, Clone, Copy)]
pub struct Record<'a> {
    pub t_s: f64,
    pub lap: u32,
    pub reference_mps: f64,
    pub pedals: Pedals,
    pub outputs: &'a Outputs,
    pub state: &'a State,
}

impl Record<'_> {
    /// This step's value of each of the catalog's columns ([`COLUMN_NAMES`]), in order.
    #[inline]
    pub fn values(&self) -> [f64; COLUMN_COUNT] {
        std::array::from_fn(|i| COLUMNS[i].value(self))
    }
}

/// How a signal is read from a step: plain functions of the step, no allocation.
#[derive(Clone, Copy)]
pub enum Read {
    Real(fn(&Record) -> f64),
    /// A limit or state flag: 0 or 1 in the per-step columns, a Boolean in the FMU.
    Flag(fn(&Limits) -> bool),
}

/// Which front ends expose a signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exposure {
    /// The per-step columns and the FMU's outputs.
    Everywhere,
    /// The per-step columns only: FMI has the time itself and the reference as an input.
    Columns,
    /// The FMU's outputs only: the per-step columns keep the layout their goldens recorded.
    Fmu,
}

/// One signal.
#[derive(Clone, Copy)]
pub struct SignalInfo {
    /// Its name everywhere, the unit last (as in the parameter keys).
    pub name: &'static str,
    /// Unit in Modelica's notation (`N.m`, `m/s2`); `None` for a plain number or a flag.
    pub unit: Option<&'static str>,
    pub description: &'static str,
    pub read: Read,
    pub exposure: Exposure,
}

impl SignalInfo {
    /// This signal's value at `record`, a flag as 0 or 1.
    #[inline(always)]
    pub fn value(&self, record: &Record) -> f64 {
        match self.read {
            Read::Real(read) => read(record),
            Read::Flag(read) => f64::from(u8::from(read(&record.outputs.limits))),
        }
    }

    pub const fn is_flag(&self) -> bool {
        matches!(self.read, Read::Flag(_))
    }

    pub const fn in_columns(&self) -> bool {
        !matches!(self.exposure, Exposure::Fmu)
    }

    pub const fn in_fmu(&self) -> bool {
        !matches!(self.exposure, Exposure::Columns)
    }
}

impl std::fmt::Debug for SignalInfo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SignalInfo")
            .field("name", &self.name)
            .field("unit", &self.unit)
            .field("exposure", &self.exposure)
            .finish_non_exhaustive()
    }
}

const fn real(
    name: &'static str,
    unit: Option<&'static str>,
    description: &'static str,
    read: fn(&Record) -> f64,
) -> SignalInfo {
    SignalInfo {
        name,
        unit,
        description,
        read: Read::Real(read),
        exposure: Exposure::Everywhere,
    }
}

const fn flag(
    name: &'static str,
    description: &'static str,
    read: fn(&Limits) -> bool,
) -> SignalInfo {
    SignalInfo {
        name,
        unit: None,
        description,
        read: Read::Flag(read),
        exposure: Exposure::Everywhere,
    }
}

const fn only(exposure: Exposure, signal: SignalInfo) -> SignalInfo {
    SignalInfo { exposure, ..signal }
}

/// Every signal; the per-step columns are these rows in this order.
pub const SIGNALS: &[SignalInfo] = &[
    only(
        Exposure::Columns,
        real("t_s", Some("s"), "Time at the end of the step", |r| r.t_s),
    ),
    only(
        Exposure::Columns,
        real(
            "reference_speed_mps",
            Some("m/s"),
            "Speed the driver follows at that time (NaN without a reference)",
            |r| r.reference_mps,
        ),
    ),
    real("speed_mps", Some("m/s"), "Vehicle speed", |r| {
        r.outputs.speed_mps
    }),
    real(
        "accelerator_cmd",
        None,
        "Accelerator as applied, 0..1 (the driver's with a reference; sanitized)",
        |r| r.outputs.accelerator,
    ),
    real(
        "brake_cmd",
        None,
        "Brake as applied, 0..1 (the driver's with a reference; sanitized)",
        |r| r.outputs.brake,
    ),
    real(
        "motor_speed_rpm",
        Some("rpm"),
        "Motor speed at the start of the step",
        |r| r.outputs.motor_speed_rpm,
    ),
    real(
        "motor_torque_nm",
        Some("N.m"),
        "Motor shaft torque: positive motoring, negative generating",
        |r| r.outputs.motor_torque_nm,
    ),
    real("pack_voltage_v", Some("V"), "Pack terminal voltage", |r| {
        r.outputs.battery.pack_voltage_v
    }),
    real(
        "pack_current_a",
        Some("A"),
        "Pack current, positive discharging",
        |r| r.outputs.battery.pack_current_a,
    ),
    real("soc", None, "Battery state of charge, 0..1", |r| {
        r.outputs.soc
    }),
    real(
        "battery_energy_wh",
        Some("Wh"),
        "Energy out of the pack so far (net of regen)",
        |r| r.state.ledger.battery_wh(),
    ),
    real("distance_m", Some("m"), "Distance driven", |r| {
        r.outputs.distance_m
    }),
    real(
        "battery_power_w",
        Some("W"),
        "Pack terminal power, positive discharging",
        |r| r.outputs.battery.pack_power_w,
    ),
    real(
        "regen_fraction",
        None,
        "Share of a full brake the motor takes",
        |r| r.outputs.brakes.regen_fraction,
    ),
    real(
        "friction_fraction",
        None,
        "Share of a full brake the friction brakes take",
        |r| r.outputs.brakes.friction_fraction,
    ),
    real(
        "tractive_force_n",
        Some("N"),
        "Tractive force at the wheels",
        |r| r.outputs.tractive_force_n,
    ),
    flag(
        "limit_motor_torque",
        "The motor's torque limit bound",
        |l| l.motor_torque,
    ),
    flag("limit_motor_power", "The motor's power limit bound", |l| {
        l.motor_power
    }),
    flag("limit_motor_rpm", "The motor was at its top speed", |l| {
        l.motor_rpm
    }),
    flag("limit_battery_power", "The pack's power limit bound", |l| {
        l.battery_power
    }),
    flag("limit_regen_power", "The regen power limit bound", |l| {
        l.regen_power
    }),
    flag(
        "battery_empty",
        "SOC at or below battery.soc_min: traction cut",
        |l| l.battery_empty,
    ),
    flag(
        "battery_full",
        "SOC at or above battery.soc_max: regen cut",
        |l| l.battery_full,
    ),
    real(
        "motor_shaft_power_w",
        Some("W"),
        "Mean motor shaft power over the step: positive motoring, negative generating",
        |r| r.outputs.motor_shaft_power_w,
    ),
    only(
        Exposure::Fmu,
        real(
            "acceleration_mps2",
            Some("m/s2"),
            "Acceleration over the step",
            |r| r.outputs.acceleration_mps2,
        ),
    ),
    only(
        Exposure::Fmu,
        real(
            "regen_energy_wh",
            Some("Wh"),
            "Energy regen returned to the pack so far",
            |r| wh(r.state.ledger.regen_recovered_j),
        ),
    ),
    only(
        Exposure::Fmu,
        real(
            "friction_brake_energy_wh",
            Some("Wh"),
            "Energy the friction brakes dissipated so far",
            |r| wh(r.state.ledger.friction_brake_j),
        ),
    ),
    only(
        Exposure::Fmu,
        real(
            "battery_temperature_c",
            Some("degC"),
            "Cell temperature at the end of the step (docs/model.md, \"Battery temperature\")",
            |r| r.state.battery_temperature_c,
        ),
    ),
    only(
        Exposure::Fmu,
        real(
            "cabin_temperature_c",
            Some("degC"),
            "Cabin temperature at the end of the step, with a cabin (docs/model.md, \"Cabin and climate control\")",
            |r| r.state.cabin_temperature_c,
        ),
    ),
    only(
        Exposure::Fmu,
        real(
            "hvac_power_w",
            Some("W"),
            "Electrical power of the cabin's HVAC and the pack's conditioning",
            |r| r.outputs.hvac_power_w,
        ),
    ),
];

/// Joules to watt-hours, divided as the run's summary divides (`regen_wh`, `friction_brake_wh`),
/// so the two agree to the bit.
fn wh(j: f64) -> f64 {
    j / 3600.0
}

/// Per-step column names of the release before this catalog, and their names now: what
/// `ev_plant compare` still reads for one release (README "Signals").
pub const RENAMED_COLUMNS: &[(&str, &str)] = &[
    ("v_ref_mps", "reference_speed_mps"),
    ("v_mps", "speed_mps"),
    ("accel_cmd", "accelerator_cmd"),
    ("motor_rpm", "motor_speed_rpm"),
    ("e_batt_wh", "battery_energy_wh"),
    ("dist_m", "distance_m"),
];

/// The signal called `name`; in a `const` a missing name fails the build.
pub const fn get(name: &str) -> &'static SignalInfo {
    match position(name) {
        Some(i) => &SIGNALS[i],
        None => panic!("no signal of that name"),
    }
}

/// The signal called `name`, if there is one.
pub fn info(name: &str) -> Option<&'static SignalInfo> {
    SIGNALS.iter().find(|s| s.name == name)
}

const fn position(name: &str) -> Option<usize> {
    let mut i = 0;
    while i < SIGNALS.len() {
        if same(SIGNALS[i].name, name) {
            return Some(i);
        }
        i += 1;
    }
    None
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// How many per-step columns there are.
pub const COLUMN_COUNT: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < SIGNALS.len() {
        if SIGNALS[i].in_columns() {
            n += 1;
        }
        i += 1;
    }
    n
};

/// The per-step columns, in order: the rows of [`SIGNALS`] they expose.
pub const COLUMNS: [&SignalInfo; COLUMN_COUNT] = {
    let mut out = [&SIGNALS[0]; COLUMN_COUNT];
    let (mut i, mut j) = (0, 0);
    while i < SIGNALS.len() {
        if SIGNALS[i].in_columns() {
            out[j] = &SIGNALS[i];
            j += 1;
        }
        i += 1;
    }
    out
};

/// The per-step column names, in order (`simulate --csv`'s header).
pub const COLUMN_NAMES: [&str; COLUMN_COUNT] = {
    let mut out = [""; COLUMN_COUNT];
    let mut j = 0;
    while j < COLUMN_COUNT {
        out[j] = COLUMNS[j].name;
        j += 1;
    }
    out
};

/// How many flags there are (limit bits of a trace).
pub const FLAG_COUNT: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < SIGNALS.len() {
        if SIGNALS[i].is_flag() {
            n += 1;
        }
        i += 1;
    }
    n
};

/// The bit of flag `name` in [`flag_bits`]: its place among the flags of [`SIGNALS`].
pub const fn flag_bit(name: &str) -> u32 {
    let mut bit = 0;
    let mut i = 0;
    while i < SIGNALS.len() {
        if SIGNALS[i].is_flag() {
            if same(SIGNALS[i].name, name) {
                return 1 << bit;
            }
            bit += 1;
        }
        i += 1;
    }
    panic!("no flag of that name")
}

/// Every flag of `limits` as one bit each ([`flag_bit`]).
#[inline]
pub fn flag_bits(limits: &Limits) -> u32 {
    SIGNALS
        .iter()
        .filter_map(|s| match s.read {
            Read::Flag(read) => Some(read(limits)),
            Read::Real(_) => None,
        })
        .enumerate()
        .fold(0, |bits, (bit, on)| bits | (u32::from(on) << bit))
}

const _: () = assert!(FLAG_COUNT <= 32, "a trace keeps the flags in a u32");

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    #[test]
    fn every_name_is_unique_and_carries_its_unit_last() {
        let names: BTreeSet<&str> = SIGNALS.iter().map(|s| s.name).collect();
        assert_eq!(names.len(), SIGNALS.len());
        let suffix = |unit: &str| match unit {
            "m/s" => "_mps",
            "m/s2" => "_mps2",
            "N.m" => "_nm",
            "rpm" => "_rpm",
            "Wh" => "_wh",
            "W" => "_w",
            "V" => "_v",
            "A" => "_a",
            "N" => "_n",
            "m" => "_m",
            "s" => "_s",
            "degC" => "_c",
            other => panic!("unit {other} has no name suffix here"),
        };
        for s in SIGNALS {
            if let Some(u) = s.unit {
                assert!(s.name.ends_with(suffix(u)), "{} in {u}", s.name);
            }
            assert!(!s.description.is_empty(), "{}", s.name);
        }
    }

    #[test]
    fn renamed_columns_name_signals_of_the_catalog_and_no_old_name_is_still_one() {
        for (old, new) in RENAMED_COLUMNS {
            assert!(info(new).is_some_and(SignalInfo::in_columns), "{new}");
            assert!(info(old).is_none(), "{old}");
        }
    }

    #[test]
    fn each_flag_has_its_own_bit() {
        let bits: Vec<u32> = SIGNALS
            .iter()
            .filter(|s| s.is_flag())
            .map(|s| flag_bit(s.name))
            .collect();
        assert_eq!(bits.len(), FLAG_COUNT);
        assert_eq!(
            bits.iter().fold(0, |a, b| a | b).count_ones() as usize,
            FLAG_COUNT
        );
        let limits = Limits {
            motor_rpm: true,
            battery_full: true,
            ..Limits::default()
        };
        assert_eq!(
            flag_bits(&limits),
            flag_bit("limit_motor_rpm") | flag_bit("battery_full")
        );
    }
}
