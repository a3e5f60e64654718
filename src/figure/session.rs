//! The picture of one session (`replay BAG --figure out.png`): the needs
//! (deficits) over time on bands coloured by the behaviour that ran, and
//! underneath what Mini sensed: the light, a user in view, touches and
//! agenda events. People read this faster than a CSV of ticks.

use crate::model::{Action, Process};
use anyhow::{Result, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One tick, as the figure needs it.
#[derive(Clone, Debug, PartialEq)]
pub struct TickPoint {
    /// Seconds from the session's start.
    pub t_s: f64,
    pub deficits: [f64; Process::COUNT],
    /// The action decided at this tick, run until the next.
    pub action: Action,
    /// Light and user intensity, 0-100.
    pub light: f64,
    pub user: f64,
}

/// What one figure shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Session {
    pub title: String,
    pub ticks: Vec<TickPoint>,
    /// Seconds from the start at which a touch sensor was pressed.
    pub touches: Vec<f64>,
    /// Seconds from the start at which an agenda event arrived.
    pub agenda: Vec<f64>,
}

/// One colour per action, in `Action::ALL` order (the "tab10" set, so that
/// neighbours differ).
const ACTION_COLOURS: [RGBColor; Action::COUNT] = [
    RGBColor(31, 119, 180),
    RGBColor(170, 170, 170),
    RGBColor(255, 127, 14),
    RGBColor(188, 189, 34),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(227, 119, 194),
    RGBColor(214, 39, 40),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
];

/// Dark lines for the needs, apart from the pale bands.
const PROCESS_COLOURS: [RGBColor; Process::COUNT] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 68, 136),
    RGBColor(187, 34, 51),
    RGBColor(204, 136, 0),
    RGBColor(0, 119, 51),
    RGBColor(102, 37, 6),
    RGBColor(119, 51, 136),
];

/// The behaviours: (from, to, action), each to the next tick's time.
fn behaviours(ticks: &[TickPoint]) -> Vec<(f64, f64, Action)> {
    let step = match ticks {
        [a, b, ..] => b.t_s - a.t_s,
        _ => 0.5,
    };
    let mut out: Vec<(f64, f64, Action)> = Vec::new();
    for (i, t) in ticks.iter().enumerate() {
        let end = ticks.get(i + 1).map_or(t.t_s + step, |n| n.t_s);
        match out.last_mut() {
            Some(last) if last.2 == t.action => last.1 = end,
            _ => out.push((t.t_s, end, t.action)),
        }
    }
    out
}

/// Draws `session` to `path` (PNG). [`super::load_font`] must have run.
pub fn draw(path: &Path, session: &Session) -> Result<()> {
    if session.ticks.is_empty() {
        return Err(anyhow!("{}: no ticks to draw", path.display()));
    }
    let root = BitMapBackend::new(path, (1500, 900)).into_drawing_area();
    paint(&root, session).map_err(|e| anyhow!("drawing {}: {e}", path.display()))
}

fn paint(root: &DrawingArea<BitMapBackend, Shift>, s: &Session) -> DrawResult {
    root.fill(&WHITE)?;
    let root = root.titled(&s.title, ("sans-serif", 26))?;
    let (plots, legend) = root.split_horizontally(1230);
    let (upper, lower) = plots.split_vertically(560);
    let minutes = |t: f64| t / 60.0;
    let last = s.ticks.last().map_or(1.0, |t| t.t_s);
    let span = minutes(last).max(1.0 / 60.0);
    // Whole minutes on a long session, tenths on a short one.
    let digits = if span >= 10.0 { 0 } else { 1 };
    let x_label = move |x: &f64| format!("{x:.digits$}");
    let runs = behaviours(&s.ticks);
    let top = s
        .ticks
        .iter()
        .flat_map(|t| t.deficits)
        .fold(1.0_f64, f64::max)
        * 1.05;

    let mut needs = ChartBuilder::on(&upper)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..span, 0.0..top)?;
    needs
        .configure_mesh()
        .disable_x_mesh()
        .y_desc("deficit (need)")
        .x_label_formatter(&x_label)
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    needs.draw_series(runs.iter().map(|&(a, b, action)| {
        let colour = ACTION_COLOURS[action.index()].mix(0.35);
        Rectangle::new([(minutes(a), 0.0), (minutes(b), top)], colour.filled())
    }))?;
    for p in Process::ALL {
        needs.draw_series(LineSeries::new(
            s.ticks
                .iter()
                .map(|t| (minutes(t.t_s), t.deficits[p.index()])),
            PROCESS_COLOURS[p.index()].stroke_width(2),
        ))?;
    }

    let mut sensed = ChartBuilder::on(&lower)
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..span, 0.0..110.0)?;
    sensed
        .configure_mesh()
        .disable_x_mesh()
        .x_desc("minutes from the start")
        .y_desc("light, user (0-100)")
        .x_label_formatter(&x_label)
        .y_labels(6)
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let user = RGBColor(31, 119, 180);
    // The user as columns, tick by tick, to the next tick.
    sensed.draw_series(s.ticks.windows(2).filter(|w| w[0].user > 0.0).map(|w| {
        let (a, b) = (minutes(w[0].t_s), minutes(w[1].t_s));
        Rectangle::new([(a, 0.0), (b, w[0].user)], user.mix(0.3).filled())
    }))?;
    sensed.draw_series(LineSeries::new(
        s.ticks.iter().map(|t| (minutes(t.t_s), t.light)),
        RGBColor(230, 150, 0).stroke_width(2),
    ))?;
    for &t in &s.agenda {
        let x = minutes(t);
        sensed.draw_series(std::iter::once(PathElement::new(
            vec![(x, 0.0), (x, 104.0)],
            BLACK.stroke_width(1),
        )))?;
    }
    sensed.draw_series(
        s.touches
            .iter()
            .map(|&t| TriangleMarker::new((minutes(t), 104.0), 6, RED.filled())),
    )?;

    draw_legend(&legend, &runs)?;
    root.present()?;
    Ok(())
}

/// Rows of the key, top down.
struct Key<'a, 'b> {
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    y: i32,
}

impl Key<'_, '_> {
    fn row(&mut self, swatch: Option<ShapeStyle>, label: &str, size: u32) -> DrawResult {
        if let Some(style) = swatch {
            let (y, a) = (self.y, self.area);
            a.draw(&Rectangle::new([(8, y + 3), (30, y + 15)], style))?;
        }
        let font = ("sans-serif", size).into_font().color(&BLACK);
        self.area.draw_text(label, &font, (38, self.y))?;
        self.y += 22;
        Ok(())
    }

    fn heading(&mut self, label: &str) -> DrawResult {
        self.y += 10;
        self.row(None, label, 18)
    }
}

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// The key, in a column of its own: the needs' lines, the behaviours that
/// ran (with their share of the time) and the stimuli.
fn draw_legend(
    area: &DrawingArea<BitMapBackend, Shift>,
    runs: &[(f64, f64, Action)],
) -> DrawResult {
    let mut key = Key { area, y: 10 };
    key.heading("needs (lines)")?;
    for p in Process::ALL {
        key.row(Some(PROCESS_COLOURS[p.index()].filled()), p.name(), 16)?;
    }
    key.heading("behaviours (bands)")?;
    let total: f64 = runs.iter().map(|(a, b, _)| b - a).sum();
    for action in Action::ALL {
        let ran: f64 = runs
            .iter()
            .filter(|r| r.2 == action)
            .map(|(a, b, _)| b - a)
            .sum();
        if ran > 0.0 {
            let style = ACTION_COLOURS[action.index()].mix(0.6).filled();
            let label = format!("{} {:.0}%", action.name(), 100.0 * ran / total);
            key.row(Some(style), &label, 16)?;
        }
    }
    key.heading("sensed (below)")?;
    key.row(Some(RGBColor(230, 150, 0).filled()), "light", 16)?;
    let user = RGBColor(31, 119, 180).mix(0.3).filled();
    key.row(Some(user), "user in view", 16)?;
    key.row(Some(RED.filled()), "touch (triangle)", 16)?;
    key.row(Some(BLACK.filled()), "agenda event (line)", 16)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tick(t_s: f64, action: Action) -> TickPoint {
        TickPoint {
            t_s,
            deficits: [0.0; Process::COUNT],
            action,
            light: 0.0,
            user: 0.0,
        }
    }

    #[test]
    fn a_behaviour_lasts_until_the_next_action() {
        use Action::*;
        let ticks: Vec<_> = [Sleep, Sleep, Talk, Sleep]
            .iter()
            .enumerate()
            .map(|(i, &a)| tick(0.5 * i as f64, a))
            .collect();
        assert_eq!(
            behaviours(&ticks),
            vec![(0.0, 1.0, Sleep), (1.0, 1.5, Talk), (1.5, 2.0, Sleep)]
        );
    }
}
