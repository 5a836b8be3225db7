//! `ev_plant simulate --compare-battery`: the same cycle and the same load pulse with the generic
//! and the equivalent-circuit battery; a table, and optionally a figure (SVG) of pack voltage and
//! current over both, drawn as the run's figures are (`ev_plant::plot`).

use std::path::Path;

use anyhow::{anyhow, Context, Result};

use ev_plant::cycle::Cycle;
use ev_plant::model::{self, BatteryModel, Caches, Params, State};
use ev_plant::output::write_file;
use ev_plant::plot::{self, run_figures, Figure, Line};
use ev_plant::sim::{self, RunOptions, Summary};

/// The load pulse: rest, then the motor's 30 kW peak at the pack, then rest again.
const PULSE_REST_BEFORE_S: f64 = 30.0;
const PULSE_ON_S: f64 = 60.0;
const PULSE_REST_AFTER_S: f64 = 300.0;
const PULSE_POWER_W: f64 = 30_000.0;
/// Sample period of the traces kept for the table and the figure [s].
const TRACE_PERIOD_S: f64 = 0.5;

/// Pack voltage and current against time.
#[derive(Default)]
struct Trace {
    t_s: Vec<f64>,
    voltage_v: Vec<f64>,
    current_a: Vec<f64>,
}

impl Trace {
    fn push(&mut self, t_s: f64, voltage_v: f64, current_a: f64) {
        self.t_s.push(t_s);
        self.voltage_v.push(voltage_v);
        self.current_a.push(current_a);
    }

    /// Voltage at the first sample at or after `t_s`.
    fn voltage_at(&self, t_s: f64) -> f64 {
        let i = self.t_s.partition_point(|&t| t < t_s - 1e-9);
        self.voltage_v[i.min(self.t_s.len() - 1)]
    }
}

fn with_model(params: &Params, model: BatteryModel) -> Params {
    let mut p = params.clone();
    p.battery.model = model;
    p
}

/// Every `TRACE_PERIOD_S`: is step `k` (1-based) on the sampling grid?
fn sampled(k: u64, dt_s: f64) -> bool {
    let every = (TRACE_PERIOD_S / dt_s).round().max(1.0) as u64;
    k.is_multiple_of(every)
}

fn pulse(params: &Params, dt_s: f64) -> Trace {
    let mut state = State::new(params);
    let mut caches = Caches::default();
    let mut trace = Trace::default();
    let cells_series = f64::from(params.battery.cells_series);
    trace.push(0.0, state.cell_rest_voltage_v(params) * cells_series, 0.0);
    let total_s = PULSE_REST_BEFORE_S + PULSE_ON_S + PULSE_REST_AFTER_S;
    let steps = (total_s / dt_s).round() as u64;
    for k in 0..steps {
        let t = k as f64 * dt_s;
        let on = (PULSE_REST_BEFORE_S..PULSE_REST_BEFORE_S + PULSE_ON_S).contains(&t);
        let out = model::step_battery(
            params,
            &mut state,
            &mut caches,
            if on { PULSE_POWER_W } else { 0.0 },
            dt_s,
        );
        if sampled(k + 1, dt_s) {
            trace.push(t + dt_s, out.pack_voltage_v, out.pack_current_a);
        }
    }
    trace
}

fn cycle_run(params: &Params, cycle: &Cycle, options: &RunOptions) -> Result<(Trace, Summary)> {
    let mut trace = Trace::default();
    let summary = sim::run(params, cycle, options, |r| {
        if sampled(r.state.step, options.dt_s) {
            let b = &r.outputs.battery;
            trace.push(r.t_s, b.pack_voltage_v, b.pack_current_a);
        }
    })?;
    Ok((trace, summary))
}

pub fn run(
    params: &Params,
    cycle: &Cycle,
    options: &RunOptions,
    plot: Option<&Path>,
) -> Result<()> {
    let models = [BatteryModel::Generic, BatteryModel::Ecm];
    let mut pulses = Vec::new();
    let mut cycles = Vec::new();
    for model in models {
        let p = with_model(params, model);
        pulses.push(pulse(&p, options.dt_s));
        cycles.push(cycle_run(&p, cycle, options)?);
    }

    let end_on = PULSE_REST_BEFORE_S + PULSE_ON_S;
    println!(
        "load pulse: {:.0} kW for {PULSE_ON_S:.0} s after {PULSE_REST_BEFORE_S:.0} s at rest, then rest (pack voltage, V)",
        PULSE_POWER_W / 1000.0
    );
    println!(
        "{:<8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>11}",
        "model", "rest", "pulse+0", "pulse end", "off+1 s", "off+10 s", "off+60 s", "off+300 s"
    );
    for (model, trace) in models.iter().zip(&pulses) {
        let at = |t: f64| trace.voltage_at(t);
        println!(
            "{:<8} {:>8.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>11.3}",
            name(*model),
            at(PULSE_REST_BEFORE_S),
            at(PULSE_REST_BEFORE_S + TRACE_PERIOD_S),
            at(end_on),
            at(end_on + 1.0),
            at(end_on + 10.0),
            at(end_on + 60.0),
            at(end_on + PULSE_REST_AFTER_S),
        );
    }
    println!();
    println!("cycle {} (dt = {} s)", cycle.name, options.dt_s);
    println!(
        "{:<8} {:>10} {:>10} {:>12} {:>12} {:>14} {:>10}",
        "model", "Wh/km", "energy Wh", "min pack V", "peak pack A", "cell heat Wh", "SOC end"
    );
    for (model, (_, s)) in models.iter().zip(&cycles) {
        println!(
            "{:<8} {:>10} {:>10.1} {:>12.3} {:>12.1} {:>14.2} {:>10.4}",
            name(*model),
            s.wh_per_km.map_or("n/a".into(), |v| format!("{v:.2}")),
            s.energy_wh,
            s.min_pack_voltage_v,
            s.peak_pack_current_a,
            s.ledger_wh.battery_ohmic,
            s.soc_end
        );
    }
    if let Some(path) = plot {
        let cycle_traces: Vec<&Trace> = cycles.iter().map(|(t, _)| t).collect();
        let pulse_traces: Vec<&Trace> = pulses.iter().collect();
        write_figure(path, &pulse_traces, &cycle_traces, &cycle.name)?;
        println!("\nfigure: {}", path.display());
    }
    Ok(())
}

fn name(model: BatteryModel) -> &'static str {
    match model {
        BatteryModel::Generic => "generic",
        BatteryModel::Ecm => "ecm",
    }
}

/// Which column of a trace a panel draws.
type Series = fn(&Trace) -> &[f64];

/// Size of the figure: four panels, each as large as one of the run's figures [px].
const FIGURE_SIZE_PX: (u32, u32) = (2 * FIGURE_PANEL_PX.0, 2 * FIGURE_PANEL_PX.1);
const FIGURE_PANEL_PX: (u32, u32) = ev_plant::plot::FIGURE_SIZE_PX;

/// Write the figure: PNG if the path ends in `.png`, SVG otherwise.
fn write_figure(path: &Path, pulses: &[&Trace], cycles: &[&Trace], cycle_name: &str) -> Result<()> {
    let pulse_title = format!("{:.0} kW load pulse", PULSE_POWER_W / 1000.0);
    let cycle_title = format!("cycle {cycle_name}");
    let voltage: Series = |t| &t.voltage_v;
    let current: Series = |t| &t.current_a;
    // Pulse (left) and cycle (right); voltage above current.
    let figures = [
        panel(&pulse_title, pulses, voltage, "pack voltage [V]"),
        panel(&cycle_title, cycles, voltage, "pack voltage [V]"),
        panel(
            &pulse_title,
            pulses,
            current,
            "pack current [A] (+ discharging)",
        ),
        panel(
            &cycle_title,
            cycles,
            current,
            "pack current [A] (+ discharging)",
        ),
    ];
    let grid = plot::Grid {
        figures: &figures,
        columns: 2,
    };
    plot::register_fonts();
    let png = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if png {
        // Drawn beside the target and renamed, so a failed run leaves no half image.
        let partial = path.with_extension("partial.png");
        let drawn = plot::write_png(&grid, &partial, FIGURE_SIZE_PX)
            .map_err(|e| anyhow!("plot: {}", e.0))
            .and_then(|()| {
                std::fs::rename(&partial, path)
                    .with_context(|| format!("{}: cannot write", path.display()))
            });
        if drawn.is_err() {
            let _ = std::fs::remove_file(&partial);
        }
        drawn
    } else {
        let svg = plot::svg_string(&grid, FIGURE_SIZE_PX).map_err(|e| anyhow!("plot: {}", e.0))?;
        write_file(path, svg.as_bytes())
            .with_context(|| format!("{}: cannot write", path.display()))
    }
}

/// One panel: a series of both models against time.
fn panel<'a>(title: &str, traces: &[&'a Trace], series: Series, y_label: &str) -> Figure<'a> {
    let mut figure = Figure::new(title, "time [s]", y_label);
    figure.x_range = (
        0.0,
        traces
            .iter()
            .flat_map(|t| t.t_s.last())
            .copied()
            .fold(1.0, f64::max),
    );
    for (trace, (label, colour)) in traces
        .iter()
        .copied()
        .zip([("generic", run_figures::BLUE), ("ecm", run_figures::RED)])
    {
        figure
            .lines
            .push(Line::borrowed(label, colour, &trace.t_s, series(trace)).width(2));
    }
    figure
}
