//! ev_fmu: the ev_model plant as an FMI 2.0 Co-Simulation FMU (README "FMU (FMI 2.0
//! Co-Simulation)").
//!
//! - [`variables`]: the one variable table (inputs, outputs, parameters) both sides build.
//! - [`description`]: modelDescription.xml and resources/params.yaml of a parameter set.
//! - [`instance`]: an instance in safe Rust (modes, parameters, the fixed-step loop, FMU state).
//! - `ffi`: the exported `fmi2…` C functions, each behind `catch_unwind`.
//!
//! The crate is built twice: as the cdylib inside the FMU, and as an rlib for `ev_plant fmu`,
//! which writes the FMU around it.

pub mod description;
mod ffi;
pub mod instance;
pub mod variables;
