//! The energy ledger as a breakdown chart: where the battery's energy went, and what regen
//! brought back.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::sim::LedgerWh;

use super::run_figures::{BLUE, DARK, GREEN, GREY, ORANGE};
use super::{Drawable, PlotError, FONT};

/// How an entry relates to the terminal balance `battery = Σ sinks`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntryKind {
    /// The net energy drawn at the pack terminals.
    Total,
    /// A term of the balance: energy that ended up there.
    Sink,
    /// Shown for information, not a term: regen's return (already netted inside the sinks) and
    /// the cells' internal ohmic loss (before the terminals).
    Memo,
}

/// One row of the breakdown.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub name: &'static str,
    pub wh: f64,
    pub kind: EntryKind,
}

/// The ledger's rows, in the order the chart and the report's table show them.
pub fn entries(l: &LedgerWh) -> Vec<Entry> {
    use EntryKind::*;
    let e = |name, wh, kind| Entry { name, wh, kind };
    vec![
        e("battery (net, at terminals)", l.battery, Total),
        e("aerodynamic drag", l.aero, Sink),
        e("rolling resistance", l.rolling, Sink),
        e("grade", l.grade, Sink),
        e("drivetrain loss", l.drivetrain_loss, Sink),
        e("motor + inverter loss", l.motor_inverter_loss, Sink),
        e("friction brakes", l.friction_brake, Sink),
        e("auxiliaries", l.auxiliary, Sink),
        e("kinetic energy (end − start)", l.kinetic, Sink),
        e("regen recovered (returned)", -l.regen_recovered, Memo),
        e("battery ohmic (inside cells)", l.battery_ohmic, Memo),
    ]
}

/// The horizontal bar chart of [`entries`].
pub struct LedgerChart<'a> {
    pub ledger: &'a LedgerWh,
    pub title: String,
}

impl Drawable for LedgerChart<'_> {
    fn draw_on<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        super::register_fonts();
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| PlotError(e.to_string());
        let rows = entries(self.ledger);
        area.fill(&WHITE).map_err(err)?;
        let lo = rows.iter().map(|r| r.wh).fold(0.0, f64::min);
        let hi = rows.iter().map(|r| r.wh).fold(0.0, f64::max);
        // Room right of the longest bar for its value.
        let span = (hi - lo).max(1.0);
        let x_range = (lo - span * 0.02).min(lo * 1.25)..hi + span * 0.22;
        let n = rows.len();
        let names: Vec<&str> = rows.iter().map(|r| r.name).collect();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FONT, 24).into_font())
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(270)
            .build_cartesian_2d(x_range, (0..n - 1).into_segmented())
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .x_desc("energy [Wh]")
            .x_label_formatter(&super::figure::tick_label)
            .axis_desc_style((FONT, 18))
            .label_style((FONT, 16))
            .y_labels(n)
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(i) => n
                    .checked_sub(1 + *i)
                    .and_then(|j| names.get(j))
                    .map_or(String::new(), |s| s.to_string()),
                _ => String::new(),
            })
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(TRANSPARENT)
            .draw()
            .map_err(err)?;
        // Row 0 at the top: plotters counts segments from the bottom.
        let bars = rows.iter().enumerate().map(|(i, r)| {
            let y = n - 1 - i;
            let color = match r.kind {
                EntryKind::Total => DARK,
                EntryKind::Sink => BLUE,
                EntryKind::Memo if r.wh < 0.0 => GREEN,
                EntryKind::Memo => ORANGE,
            };
            let mut bar = Rectangle::new(
                [
                    (0.0, SegmentValue::Exact(y)),
                    (r.wh, SegmentValue::Exact(y + 1)),
                ],
                color.filled(),
            );
            bar.set_margin(5, 5, 0, 0);
            bar
        });
        chart.draw_series(bars).map_err(err)?;
        let total = self.ledger.battery.abs().max(1e-9);
        let labels = rows.iter().enumerate().map(|(i, r)| {
            let text = if r.kind == EntryKind::Total {
                format!("{} Wh", rounded(r.wh, 1))
            } else {
                format!(
                    "{} Wh ({} %)",
                    rounded(r.wh, 1),
                    rounded(100.0 * r.wh / total, 1)
                )
            };
            Text::new(
                text,
                (
                    r.wh.max(0.0) + span * 0.01,
                    SegmentValue::CenterOf(n - 1 - i),
                ),
                (FONT, 15)
                    .into_font()
                    .color(&GREY)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            )
        });
        chart.draw_series(labels).map_err(err)?;
        Ok(())
    }
}

/// `value` with `decimals` decimals, without the sign of a value that rounds to zero: a
/// kinetic energy of −0.00004 Wh reads "0.0", not "−0.0".
pub fn rounded(value: f64, decimals: usize) -> String {
    let text = format!("{value:.decimals$}");
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_string()
    } else {
        text
    }
}
