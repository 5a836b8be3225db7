//! `ev_plant autoware-maps`: the model's accelerator and brake maps in the CSV format of
//! Autoware's `raw_vehicle_cmd_converter` (README "Autoware").

use std::path::PathBuf;

use anyhow::Result;
use ev_plant::autoware::maps::PedalMaps;
use ev_plant::config;

use super::VehicleArgs;

#[derive(clap::Args)]
pub struct AutowareMapsArgs {
    /// Directory to write accel_map.csv and brake_map.csv into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub vehicle: VehicleArgs,
    /// State of charge the maps are computed at, 0..1; default: the parameters' battery.soc_initial.
    #[arg(long)]
    pub soc: Option<f64>,
    /// Last speed column [km/h] (columns every 5 km/h); default: the fastest at which every
    /// accelerator row still gives a distinct acceleration, which the converter requires.
    #[arg(long)]
    pub max_speed_kmh: Option<f64>,
}

pub fn run(args: &AutowareMapsArgs) -> Result<()> {
    let params = config::load(
        args.vehicle.params.as_deref(),
        "vehicle_plant",
        &args.vehicle.overrides,
    )?;
    let soc = args.soc.unwrap_or(params.battery.soc_initial);
    let maps = PedalMaps::compute(&params, soc, args.max_speed_kmh)?;
    let last_kmh = maps.accel.speeds_mps.last().copied().unwrap_or(0.0) * 3.6;
    for path in maps.write(&args.out)? {
        println!("wrote {}", path.display());
    }
    println!(
        "{} pedal rows x {} speeds (0 to {last_kmh:.0} km/h), flat ground, SOC {soc}, from {}",
        maps.accel.pedals.len(),
        maps.accel.speeds_mps.len(),
        args.vehicle.source()
    );
    Ok(())
}
