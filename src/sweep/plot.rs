//! The sweep's PNG plots: temperature error against cost (`sweep.png`) and
//! the stability heat map (`stability.png`). A plot that cannot be drawn is
//! a warning; the numbers are in the CSV and Markdown tables.

use super::accuracy::Accuracy;
use super::stability::{Stability, StabilityGrid, cell_text};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

type Res = std::result::Result<(), String>;

fn e(x: &dyn std::fmt::Display) -> String {
    x.to_string()
}

const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 90, 200),
    RGBColor(220, 30, 30),
    RGBColor(0, 150, 60),
    RGBColor(170, 0, 170),
    RGBColor(0, 160, 170),
    RGBColor(0, 0, 0),
    RGBColor(230, 140, 0),
];

/// Two panels, kinetic and configurational: |relative error| against the
/// cost per particle per unit time (the most threads timed), log–log, one
/// line per integrator through its Δt points; baoab's kT after its
/// thermostat as a thin line of the same colour. The 1 % line is grey.
pub fn error_against_cost(path: &Path, acc: &Accuracy, grid: &super::accuracy::AccuracyGrid) -> Res {
    crate::io::series::register_font();
    let threads = grid.cost_threads.iter().copied().max().unwrap_or(1);
    let floor = 1e-4;
    let names = super::scheme_names(acc.points.iter().map(|p| p.integrator.name()));
    // (label, colour index, thin, points (cost, |err|)) per panel.
    type Line = (String, usize, bool, Vec<(f64, f64)>);
    let mut panels: [Vec<Line>; 2] = [Vec::new(), Vec::new()];
    for (k, n) in names.iter().enumerate() {
        let mut pts: Vec<_> = acc.points.iter().filter(|p| p.integrator.name() == *n && p.ok()).collect();
        pts.sort_by(|a, b| a.dt.total_cmp(&b.dt));
        let cost = |p: &super::accuracy::Point| p.cost.iter().find(|c| c.0 == threads).map_or(f64::NAN, |c| c.1);
        let line = |f: &dyn Fn(&super::accuracy::Point) -> f64| -> Vec<(f64, f64)> {
            pts.iter()
                .map(|p| (cost(p), (f(p) - acc.kt0).abs() / acc.kt0))
                .filter(|(c, v)| c.is_finite() && *c > 0.0 && v.is_finite())
                .map(|(c, v)| (c, v.max(floor)))
                .collect()
        };
        panels[0].push((n.to_string(), k, false, line(&|p| p.kt.0)));
        if pts.iter().any(|p| p.kt_after_thermostat.is_some()) {
            panels[0].push((
                format!("{n}, after O"),
                k,
                true,
                line(&|p| p.kt_after_thermostat.map_or(f64::NAN, |a| a.0)),
            ));
        }
        panels[1].push((n.to_string(), k, false, line(&|p| p.kt_conf.0)));
    }
    let all: Vec<(f64, f64)> = panels.iter().flatten().flat_map(|l| l.3.iter().copied()).collect();
    if all.is_empty() {
        return Err("no point with a cost and a temperature yet".into());
    }
    let (cx0, cx1) = all.iter().fold((f64::INFINITY, 0.0f64), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (ey1,) = all.iter().fold((0.011f64,), |a, p| (a.0.max(p.1),));
    let root = BitMapBackend::new(path, (1400, 620)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let areas = root.split_evenly((1, 2));
    let titles = ["kinetic kT", "configurational kT"];
    for (area, (lines, title)) in areas.iter().zip(panels.iter().zip(titles)) {
        let mut chart = ChartBuilder::on(area)
            .caption(format!("|{title} − kT| / kT against cost ({threads} thread(s))"), ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d((cx0 / 1.3..cx1 * 1.3).log_scale(), (floor..ey1 * 1.5).log_scale())
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("wall s per particle per unit time")
            .y_desc("relative error")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|x| e(&x))?;
        let grey = RGBColor(150, 150, 150);
        chart
            .draw_series(LineSeries::new(vec![(cx0 / 1.3, 0.01), (cx1 * 1.3, 0.01)], grey.stroke_width(1)))
            .map_err(|x| e(&x))?;
        for (label, k, thin, pts) in lines {
            let c = PALETTE[k % PALETTE.len()];
            let style = if *thin { c.stroke_width(1) } else { c.stroke_width(2) };
            chart
                .draw_series(LineSeries::new(pts.clone(), style))
                .map_err(|x| e(&x))?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, c.filled()))).map_err(|x| e(&x))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))
}

/// One panel per integrator: a ∈ rows, γ ∈ columns, each cell coloured by
/// log₂(largest stable Δt / starting Δt) over the map's range (red the
/// smallest, green the largest, grey none stable) and labelled with the Δt and the kT error there.
pub fn stability_map(path: &Path, st: &Stability, grid: &StabilityGrid) -> Res {
    crate::io::series::register_font();
    let names = super::scheme_names(st.cells.iter().map(|c| c.integrator.name()));
    if names.is_empty() {
        return Err("no cell yet".into());
    }
    let cols = names.len().min(3);
    let rows = names.len().div_ceil(cols);
    let root = BitMapBackend::new(path, (520 * cols as u32, 330 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let panels = root.split_evenly((rows, cols));
    // The colour scale spans the map's own range of log₂(Δt / start).
    let logs = st.cells.iter().filter_map(|c| c.dt_stable).map(|dt| (dt / st.grid_dt_start).log2());
    let (lo, hi) = logs.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| (a.0.min(v), a.1.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo, hi.max(lo + 1.0)) } else { (0.0, 1.0) };
    let font = ("sans-serif", 13).into_font();
    let centre = |f: &FontDesc<'static>| TextStyle::from(f.clone()).pos(Pos::new(HPos::Center, VPos::Center));
    for (panel, n) in panels.iter().zip(&names) {
        let area = panel.titled(n, ("sans-serif", 20)).map_err(|x| e(&x))?;
        let (w, h) = area.dim_in_pixel();
        let (left, top, bottom) = (70i32, 20i32, 30i32);
        let cw = (w as i32 - left - 10) / grid.gammas.len().max(1) as i32;
        let ch = (h as i32 - top - bottom) / grid.a_values.len().max(1) as i32;
        for (gi, g) in grid.gammas.iter().enumerate() {
            let x = left + gi as i32 * cw + cw / 2;
            area.draw(&Text::new(format!("γ = {g}"), (x, h as i32 - bottom / 2), centre(&font))).map_err(|x| e(&x))?;
        }
        for (ai, a) in grid.a_values.iter().enumerate() {
            let y = top + ai as i32 * ch + ch / 2;
            area.draw(&Text::new(format!("a = {a}"), (left / 2, y), centre(&font))).map_err(|x| e(&x))?;
            for (gi, g) in grid.gammas.iter().enumerate() {
                let Some(c) = st.cells.iter().find(|c| c.integrator.name() == *n && c.a == *a && c.gamma == *g) else {
                    continue;
                };
                let colour = match c.dt_stable {
                    Some(dt) => {
                        let v = ((dt / st.grid_dt_start).log2() - lo) / (hi - lo);
                        HSLColor(0.33 * v.clamp(0.0, 1.0), 0.65, 0.6)
                    }
                    None => HSLColor(0.0, 0.0, 0.55),
                };
                let x0 = left + gi as i32 * cw;
                let y0 = top + ai as i32 * ch;
                area.draw(&Rectangle::new([(x0 + 1, y0 + 1), (x0 + cw - 1, y0 + ch - 1)], colour.filled()))
                    .map_err(|x| e(&x))?;
                let text = cell_text(c, st.kt0);
                let (l1, l2) = match text.split_once(" (") {
                    Some((a, b)) => (format!("Δt {a}"), format!("({b}")),
                    None => (text.clone(), String::new()),
                };
                area.draw(&Text::new(l1, (x0 + cw / 2, y0 + ch / 2 - 9), centre(&font))).map_err(|x| e(&x))?;
                area.draw(&Text::new(l2, (x0 + cw / 2, y0 + ch / 2 + 9), centre(&font))).map_err(|x| e(&x))?;
            }
        }
    }
    root.present().map_err(|x| e(&x))
}
