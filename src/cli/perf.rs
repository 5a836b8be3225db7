//! `ev_plant perf`: the standard performance tests of a vehicle, one or all.

use anyhow::Result;
use clap::{Args, ValueEnum};

use ev_plant::config;
use ev_plant::cycle::{self, Cycle};
use ev_plant::model::performance::{self, MPS_PER_KMH};
use ev_plant::model::Params;
use ev_plant::report::speed_mark_text;
use ev_plant::sim::{self, RunOptions};

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Test {
    /// Every test below.
    All,
    /// Full accelerator from standstill: time and distance to each --to-kmh speed.
    Accel,
    /// Where full-accelerator traction meets the road load, and what limits it.
    TopSpeed,
    /// Steepest grade held from standstill and at each --grade-at-kmh speed.
    Grade,
    /// Largest motor torque the cycle's launches ask for (below 20 km/h).
    Start,
    /// Continuous motor and battery power at --cruise-kmh.
    Cruise,
    /// Drive the cycle again and again until the battery is empty.
    Range,
}

#[derive(Args)]
pub struct PerfArgs {
    /// Which test.
    #[arg(value_enum, default_value = "all")]
    pub test: Test,
    #[command(flatten)]
    pub vehicle: super::VehicleArgs,
    /// Cycle for the starting-torque and range tests (built-in name or CSV file).
    #[arg(long, default_value = cycle::DEFAULT_CYCLE)]
    pub cycle: String,
    /// Integration step of the acceleration and range runs [s].
    #[arg(long, default_value_t = 0.01, value_parser = super::dt_arg)]
    pub dt: f64,
    /// Target speeds of the acceleration test [km/h] [default: 50,100].
    #[arg(long = "to-kmh", value_delimiter = ',')]
    pub to_kmh: Option<Vec<f64>>,
    /// Speeds of the gradeability test besides standstill [km/h] [default: 20].
    #[arg(long = "grade-at-kmh", value_delimiter = ',')]
    pub grade_at_kmh: Option<Vec<f64>>,
    /// Cruise speed [km/h] [default: 50].
    #[arg(long = "cruise-kmh")]
    pub cruise_kmh: Option<f64>,
    /// Share of the weight on the driven axle, for the adhesion limit (the parameter file has
    /// no axle loads).
    #[arg(long)]
    pub driven_axle_share: Option<f64>,
    /// Range test at each ambient temperature [°C]: START:STOP:STEP, [A, B, …] or one value
    /// (`--ambient-c=-10:45:5`); needs parameters that model temperature (docs/model.md,
    /// "Battery temperature"). The cells start at the ambient unless
    /// battery.temperature_initial_c says otherwise.
    #[arg(long = "ambient-c", allow_hyphen_values = true)]
    pub ambient_c: Option<String>,
    /// Directory for the --ambient-c figure (range_vs_ambient.png and .svg).
    #[arg(long)]
    pub plots: Option<std::path::PathBuf>,
}

const DEFAULT_TO_KMH: [f64; 2] = [50.0, 100.0];
const DEFAULT_GRADE_AT_KMH: [f64; 1] = [20.0];
const DEFAULT_CRUISE_KMH: f64 = 50.0;

fn test_name(test: Test) -> String {
    test.to_possible_value()
        .map_or(String::new(), |v| v.get_name().to_string())
}

/// An option of a test that is not run would be ignored: refused, naming the test it is for.
fn refuse_unused_options(args: &PerfArgs) -> Result<()> {
    let given = [
        ("--to-kmh", args.to_kmh.is_some(), Test::Accel),
        ("--grade-at-kmh", args.grade_at_kmh.is_some(), Test::Grade),
        (
            "--driven-axle-share",
            args.driven_axle_share.is_some(),
            Test::Grade,
        ),
        ("--cruise-kmh", args.cruise_kmh.is_some(), Test::Cruise),
        ("--ambient-c", args.ambient_c.is_some(), Test::Range),
    ];
    if args.plots.is_some() && args.ambient_c.is_none() {
        anyhow::bail!("--plots draws the --ambient-c study: give --ambient-c too");
    }
    for (flag, given, test) in given {
        if given && args.test != Test::All && args.test != test {
            anyhow::bail!(
                "{flag} is an option of the {} test, which `perf {}` does not run",
                test_name(test),
                test_name(args.test)
            );
        }
    }
    Ok(())
}

fn print_rows(rows: &[(String, String)]) {
    let width = rows
        .iter()
        .map(|(k, _)| k.chars().count())
        .max()
        .unwrap_or(0);
    for (k, v) in rows {
        println!("{k:<width$}  {v}");
    }
}

pub fn run(args: &PerfArgs) -> Result<()> {
    let params = config::load(
        args.vehicle.params.as_deref(),
        "vehicle_plant",
        &args.vehicle.overrides,
    )?;
    refuse_unused_options(args)?;
    let driven_axle_share = args
        .driven_axle_share
        .unwrap_or(performance::DEFAULT_DRIVEN_AXLE_SHARE);
    if !(driven_axle_share > 0.0 && driven_axle_share <= 1.0) {
        anyhow::bail!("--driven-axle-share must be in (0, 1], got {driven_axle_share}");
    }
    let to_kmh = args.to_kmh.clone().unwrap_or(DEFAULT_TO_KMH.to_vec());
    let grade_at_kmh = args
        .grade_at_kmh
        .clone()
        .unwrap_or(DEFAULT_GRADE_AT_KMH.to_vec());
    let cruise_kmh = args.cruise_kmh.unwrap_or(DEFAULT_CRUISE_KMH);
    let wants = |t: Test| args.test == Test::All || args.test == t;
    let mut rows: Vec<(String, String)> = Vec::new();
    let top = performance::top_speed(&params);
    if wants(Test::Accel) {
        let targets: Vec<f64> = to_kmh.iter().map(|v| v * MPS_PER_KMH).collect();
        let marks = performance::acceleration(&params, &targets, args.dt);
        for (kmh, mark) in to_kmh.iter().zip(marks) {
            rows.push((
                format!("0-{kmh} km/h (full accelerator)"),
                speed_mark_text(
                    mark.map(|m| m.time_s),
                    mark.map(|m| m.distance_m),
                    top.speed_mps * 3.6,
                ),
            ));
        }
    }
    if wants(Test::TopSpeed) {
        rows.push((
            "top speed".into(),
            format!(
                "{:.1} km/h at {:.0} rpm, limited by {}",
                top.speed_mps * 3.6,
                top.motor_speed_rpm,
                top.limit.describe()
            ),
        ));
    }
    if wants(Test::Grade) {
        let speeds = std::iter::once(0.0).chain(grade_at_kmh.iter().copied());
        for kmh in speeds {
            let g = performance::gradeability(&params, kmh * MPS_PER_KMH, driven_axle_share);
            rows.push((
                format!("gradeability at {kmh} km/h"),
                format!(
                    "{:.1} % ({:.1}°), limited by {} ({:.0} % of the weight on the driven axle)",
                    g.grade_pct,
                    g.grade_rad.to_degrees(),
                    g.limit.describe(),
                    driven_axle_share * 100.0
                ),
            ));
        }
    }
    let ambients_c = args
        .ambient_c
        .as_deref()
        .map(|spec| ambient_values(&params, spec))
        .transpose()?;
    let needs_cycle = wants(Test::Start) || wants(Test::Range);
    let cycle = if needs_cycle {
        Some(Cycle::load(&args.cycle)?)
    } else {
        None
    };
    if let (true, Some(c)) = (wants(Test::Start), &cycle) {
        let s = performance::starting_torque_required(
            &params,
            &c.time_s,
            &c.speed_mps,
            c.grade_rad.as_deref(),
        );
        rows.push((
            format!("starting torque required ({})", c.name),
            starting_torque_text(&params, s),
        ));
    }
    if wants(Test::Cruise) {
        let c = performance::cruise(&params, cruise_kmh * MPS_PER_KMH);
        rows.push((
            format!("cruise at {} km/h", cruise_kmh),
            format!(
                "road load {:.0} N; motor {:.0} rpm, {:.1} N·m, {:.0} W; battery {:.0} W ({}){}",
                c.road_load_n,
                c.motor_speed_rpm,
                c.motor_torque_nm,
                c.motor_shaft_power_w,
                c.battery_power_w,
                ev_plant::report::wh_per_km_text(c.wh_per_km),
                if c.sustainable {
                    ""
                } else {
                    "; NOT sustainable: above the full-accelerator force"
                }
            ),
        ));
    }
    if let (true, Some(c), Some(ambients_c)) = (wants(Test::Range), &cycle, &ambients_c) {
        let study = ambient_study(&params, c, args.dt, ambients_c)?;
        for point in &study {
            rows.push((
                format!("driven range ({}) at {} °C", c.name, point.ambient_c),
                range_text(&point.summary),
            ));
        }
        if let Some(dir) = &args.plots {
            let [png, _] = plot_ambient_study(&study, &c.name, dir)?;
            println!("wrote {} (and .svg)", png.display());
        }
    } else if let (true, Some(c)) = (wants(Test::Range), &cycle) {
        let options = RunOptions {
            dt_s: args.dt,
            until_empty: true,
            ..RunOptions::default()
        };
        let s = sim::run(&params, c, &options, |_| {})?;
        rows.push((format!("driven range ({})", c.name), range_text(&s)));
    }
    print_rows(&rows);
    Ok(())
}

/// A range run's row: how far, in how many laps, at what consumption, and the cells'
/// temperature when the run models it.
fn range_text(s: &sim::Summary) -> String {
    let driven = match s.driven_range_km {
        Some(km) => format!("{km:.1} km"),
        None => format!(
            "not empty after {} laps, the cap ({:.1} km)",
            s.laps, s.distance_km
        ),
    };
    let mut text = format!(
        "{driven} in {} laps, {}; estimate from usable energy {}",
        s.laps,
        ev_plant::report::wh_per_km_text(s.wh_per_km),
        ev_plant::report::km_text(s.range_km)
    );
    if let Some(t) = &s.temperature {
        text += &format!(
            "; battery {}",
            ev_plant::report::battery_temperature_text(t)
        );
    }
    text
}

/// The ambient temperatures of `--ambient-c`, each a valid `environment.ambient_temperature_c`;
/// refused when the parameters model no temperature (every point would be the same run).
fn ambient_values(params: &Params, spec: &str) -> Result<Vec<f64>> {
    const KEY: &str = "environment.ambient_temperature_c";
    // A cabin's HVAC follows the ambient too (docs/model.md, "Cabin and climate control").
    if !params.models_temperature() && !params.models_cabin() {
        anyhow::bail!(
            "--ambient-c: these parameters model no temperature, so every ambient gives the same \
             run; set battery.thermal.model=lumped and/or battery.temperature_effects.model=\
             arrhenius (docs/model.md, \"Battery temperature\"), or cabin.model=lumped"
        );
    }
    let assignment = format!("{KEY}={spec}");
    let values = match ev_model::study::grid::parse_axis(&assignment)
        .map_err(|e| anyhow::anyhow!("--ambient-c {spec}: {e}"))?
    {
        Some(axis) => axis.values,
        None => vec![spec
            .trim()
            .parse::<f64>()
            .map_err(|_| anyhow::anyhow!("--ambient-c {spec}: not a number or a range"))?],
    };
    for &ambient_c in &values {
        ambient_params(params, ambient_c)
            .validate()
            .map_err(|e| anyhow::anyhow!("--ambient-c {spec}: {e}"))?;
    }
    Ok(values)
}

fn ambient_params(params: &Params, ambient_c: f64) -> Params {
    let mut p = params.clone();
    p.environment.ambient_temperature_c = ambient_c;
    p
}

/// One point of the ambient study.
struct AmbientPoint {
    ambient_c: f64,
    summary: sim::Summary,
}

/// The range test at each ambient, in parallel, in the order given.
fn ambient_study(
    params: &Params,
    cycle: &Cycle,
    dt_s: f64,
    ambients_c: &[f64],
) -> Result<Vec<AmbientPoint>> {
    use rayon::prelude::*;
    let options = RunOptions {
        dt_s,
        until_empty: true,
        ..RunOptions::default()
    };
    ambients_c
        .par_iter()
        .map(|&ambient_c| {
            let summary = sim::run(&ambient_params(params, ambient_c), cycle, &options, |_| {})?;
            Ok(AmbientPoint { ambient_c, summary })
        })
        .collect()
}

/// Driven range and consumption against the ambient, side by side.
fn plot_ambient_study(
    study: &[AmbientPoint],
    cycle_name: &str,
    dir: &std::path::Path,
) -> Result<[std::path::PathBuf; 2]> {
    use ev_plant::plot::{self, run_figures, Figure, Line};
    std::fs::create_dir_all(dir)?;
    let x: Vec<f64> = study.iter().map(|p| p.ambient_c).collect();
    let range_km = study
        .iter()
        .map(|p| p.summary.driven_range_km.unwrap_or(f64::NAN))
        .collect();
    let wh_per_km = study
        .iter()
        .map(|p| p.summary.wh_per_km.unwrap_or(f64::NAN))
        .collect();
    let mut range = Figure::new(
        format!("Driven range until empty, {cycle_name}"),
        "ambient temperature [°C]",
        "range [km]",
    );
    range
        .lines
        .push(Line::new("driven range", run_figures::BLUE, &x, range_km));
    let mut energy = Figure::new(
        format!("Energy consumption, {cycle_name}"),
        "ambient temperature [°C]",
        "consumption [Wh/km]",
    );
    energy
        .lines
        .push(Line::new("Wh/km", run_figures::ORANGE, &x, wh_per_km));
    plot::register_fonts();
    let figures = [range, energy];
    let grid = plot::Grid {
        figures: &figures,
        columns: 2,
    };
    Ok(plot::write_png_and_svg(
        &grid,
        dir,
        "range_vs_ambient",
        (2 * plot::FIGURE_SIZE_PX.0, plot::FIGURE_SIZE_PX.1),
    )?)
}

fn starting_torque_text(params: &Params, s: performance::StartingTorque) -> String {
    let t_max = params.motor.max_torque_nm;
    let verdict = if s.required_nm > t_max {
        format!("above T_max = {t_max} N·m: the motor saturates at launch")
    } else {
        format!(
            "{:.0} % of T_max = {t_max} N·m",
            100.0 * s.required_nm / t_max
        )
    };
    format!(
        "{:.1} N·m at t = {:.0} s, {verdict}",
        s.required_nm, s.time_s
    )
}
