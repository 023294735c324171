//! The observables' time series beside the summary: one CSV per series
//! (`<name>.csv`, a header line of column names, then one row per point) and
//! PNG plots (plotters' bitmap backend; text from a bundled DejaVu Sans
//! subset, so no system font library is needed) of the VACF, the MSD, the
//! Green–Kubo running integral, g(r), the velocity distribution and the
//! transverse currents.
//!
//! A plot that cannot be drawn is a warning, never a failed run: the numbers
//! are in the CSV.

use crate::error::{Error, Result};
use crate::observe::Series;
use plotters::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::Once;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
static REGISTER: Once = Once::new();

/// Writes every series as CSV and the standard plots; returns the file names.
pub fn write_all(out: &Path, series: &[Series]) -> Result<Vec<String>> {
    let mut files = Vec::new();
    for s in series {
        let name = format!("{}.csv", s.name);
        write_csv(&out.join(&name), s)?;
        files.push(name);
    }
    for s in series {
        let png = format!("{}.png", s.name);
        match plot(&out.join(&png), s) {
            Ok(true) => files.push(png),
            Ok(false) => {}
            Err(e) => log::warn!("{}: plot not drawn: {e}", out.join(&png).display()),
        }
    }
    Ok(files)
}

fn write_csv(path: &Path, s: &Series) -> Result<()> {
    let mut text = String::new();
    let names: Vec<&str> = s.columns.iter().map(|c| c.0.as_str()).collect();
    text.push_str(&names.join(","));
    text.push('\n');
    let rows = s.columns.iter().map(|c| c.1.len()).max().unwrap_or(0);
    for r in 0..rows {
        let row: Vec<String> =
            s.columns.iter().map(|c| c.1.get(r).map_or(String::new(), |v| format!("{v:.10e}"))).collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    let mut f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    f.write_all(text.as_bytes()).map_err(|e| Error::io(path, e))
}

/// Reads a CSV written by [`write_all`] back into a series named after the
/// file stem. Errors name the file, the line and what was expected.
pub fn read_csv(path: &Path) -> Result<Series> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut lines = text.lines();
    let header =
        lines.next().ok_or_else(|| Error::input(&file, "line 1", "empty file; expected a header of column names"))?;
    let names: Vec<String> = header.split(',').map(|n| n.trim().to_string()).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for (k, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(Error::input(
                &file,
                format!("line {}", k + 2),
                format!("{} fields; the header names {}", fields.len(), names.len()),
            ));
        }
        for (c, f) in fields.iter().enumerate() {
            let f = f.trim();
            if f.is_empty() {
                continue; // a shorter column ends here
            }
            let v = f.parse::<f64>().map_err(|_| {
                Error::input(&file, format!("line {}, column {}", k + 2, names[c]), format!("`{f}` is not a number"))
            })?;
            cols[c].push(v);
        }
    }
    let name = path.file_stem().map_or(String::new(), |s| s.to_string_lossy().into_owned());
    Ok(Series { name, columns: names.into_iter().zip(cols).collect() })
}

/// One curve: label, x, y.
type Curve<'a> = (String, &'a [f64], Vec<f64>);

/// Draws the plot of a known series; `Ok(false)` for series without one.
fn plot(path: &Path, s: &Series) -> std::result::Result<bool, String> {
    let col = |n: &str| s.column(n).ok_or_else(|| format!("series {} has no column {n}", s.name));
    let prefixed = |p: &str| -> Vec<(String, Vec<f64>)> {
        s.columns
            .iter()
            .filter(|c| c.0 == p || (c.0.starts_with(&format!("{p}_")) && !c.0.contains("stderr")))
            .map(|c| (c.0.clone(), c.1.clone()))
            .collect()
    };
    let (title, xl, yl, curves): (&str, &str, String, Vec<Curve>) = match s.name.as_str() {
        "vacf" => {
            let t = col("time")?;
            let c = prefixed("vacf").into_iter().map(|(n, y)| (n, t, y)).collect();
            ("velocity autocorrelation", "t", "⟨v(0)·v(t)⟩".into(), c)
        }
        "msd" => {
            let t = col("time")?;
            let c = prefixed("msd").into_iter().map(|(n, y)| (n, t, y)).collect();
            ("mean-squared displacement", "t", "⟨|r(t) − r(0)|²⟩".into(), c)
        }
        "stress_acf" => {
            let t = col("time")?;
            let eta = col("viscosity")?;
            let se = col("viscosity_stderr")?;
            let mut c: Vec<Curve> = vec![
                ("η(t)".into(), t, eta.to_vec()),
                ("η(t) ± σ".into(), t, eta.iter().zip(se).map(|(a, b)| a + b).collect()),
                ("η(t) ± σ ".into(), t, eta.iter().zip(se).map(|(a, b)| a - b).collect()),
            ];
            for p in ["kinetic", "conservative", "dissipative", "random"] {
                if let Some(y) = s.column(&format!("viscosity_{p}")) {
                    c.push((p.into(), t, y.to_vec()));
                }
            }
            ("Green–Kubo running integral", "t", "η(t) = (V/kT) ∫ C dt".into(), c)
        }
        "transverse_current" => {
            let t = col("time")?;
            let c = prefixed("acf").into_iter().map(|(n, y)| (format!("k{}", &n[3..]), t, y)).collect();
            ("transverse current, Ĉ(k, t) = C⊥(k, t)/C⊥(k, 0)", "t", "Ĉ(k, t)".into(), c)
        }
        "rdf" => {
            let r = col("r")?;
            ("radial distribution function", "r", "g(r)".into(), vec![("g(r)".into(), r, col("g")?.to_vec())])
        }
        "velocity_distribution" => {
            let u = col("u")?;
            let mut c: Vec<Curve> = vec![("Maxwell–Boltzmann".into(), u, col("maxwell_boltzmann")?.to_vec())];
            for (n, y) in prefixed("density") {
                c.push((n, u, y));
            }
            ("velocity components", "v √(m/kT)", "density".into(), c)
        }
        _ => return Ok(false),
    };
    draw(path, title, xl, &yl, &curves)?;
    Ok(true)
}

/// Registers the bundled font as plotters' "sans-serif" (once per process).
pub(crate) fn register_font() {
    REGISTER.call_once(|| {
        if plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_err() {
            log::warn!("the bundled plot font could not be read");
        }
    });
}

fn draw(path: &Path, title: &str, xl: &str, yl: &str, curves: &[Curve]) -> std::result::Result<(), String> {
    register_font();
    let finite = |v: &f64| v.is_finite();
    let xs = curves.iter().flat_map(|c| c.1.iter().copied().filter(finite));
    let ys = curves.iter().flat_map(|c| c.2.iter().copied().filter(finite));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |a, x| (a.0.min(x), a.1.max(x)));
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |a, y| (a.0.min(y), a.1.max(y)));
    if !(x0.is_finite() && x1 > x0 && y0.is_finite() && y1.is_finite()) {
        return Err("no finite points to draw".into());
    }
    let pad = 0.05 * (y1 - y0).max(1e-12 * y1.abs().max(1.0));
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    let e = |e: &dyn std::fmt::Display| e.to_string();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|x| e(&x))?;
    chart.configure_mesh().x_desc(xl).y_desc(yl).label_style(("sans-serif", 16)).draw().map_err(|x| e(&x))?;
    let palette = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK, RGBColor(230, 140, 0)];
    for (k, (label, x, y)) in curves.iter().enumerate() {
        let colour = palette[k % palette.len()];
        let pts: Vec<(f64, f64)> =
            x.iter().zip(y).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).collect();
        let style = if label.contains('±') { colour.stroke_width(1) } else { colour.stroke_width(2) };
        let series = chart.draw_series(LineSeries::new(pts, style)).map_err(|x| e(&x))?;
        if !label.ends_with(' ') {
            series.label(label.as_str()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour));
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}
