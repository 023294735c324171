//! The stability map (`fluctus sweep --stability`): for each integrator and
//! each (γ, a) of the grid — γ of every DPD thermostat of the case, a of
//! every DPD pair — Δt doubles from the starting Δt until the run blows up
//! (the run's clean stop: status "unstable", its step and cause); when the
//! starting Δt already blows up it halves, at most six times. Each try runs
//! `time` time units (at least 100 steps; the first fifth equilibration).
//! The largest stable Δt is the map's entry, with the kinetic temperature
//! there — a scheme can stay stable far beyond the Δt where its temperature
//! is still right, so read the two together.
//!
//! `stability.csv` has every try; `stability.md` the map as tables;
//! `stability.png` a heat map of log₂(largest stable Δt), one panel per
//! integrator.

use super::{
    SweepOptions, estimate, load_point, num, pool, run_point, set_integrator, sig, steps_for, unstable_step,
    write_table,
};
use crate::case::PairPhysics;
use crate::error::{Error, Result};
use crate::integrate::Integrator;
use crate::io::outdir::OutputDir;

/// The map's axes and run length.
pub struct StabilityGrid {
    pub gammas: Vec<f64>,
    pub a_values: Vec<f64>,
    pub dt_start: f64,
    /// Simulated time of each try.
    pub time: f64,
    /// Most doublings above `dt_start` (and halvings below: 6).
    pub max_doublings: u32,
}

pub const FILES: [&str; 3] = ["stability.csv", "stability.md", "stability.png"];

/// One try: a run at one Δt.
#[derive(Clone, Debug)]
pub struct Try {
    pub integrator: Integrator,
    pub gamma: f64,
    pub a: f64,
    pub dt: f64,
    pub status: String,
    pub unstable_step: Option<u64>,
    pub message: String,
    pub kt: (f64, f64),
}

/// One cell of the map.
#[derive(Clone, Debug)]
pub struct Cell {
    pub integrator: Integrator,
    pub gamma: f64,
    pub a: f64,
    /// Largest stable Δt tried, with its kT; `None` if none was stable.
    pub dt_stable: Option<f64>,
    pub kt: (f64, f64),
    /// The first Δt that blew up (`None`: stable up to the last doubling).
    pub dt_unstable: Option<f64>,
    /// A Δt the case refused (its own time-step limits), which ended the
    /// doubling there.
    pub refused: Option<f64>,
}

pub struct Stability {
    pub kt0: f64,
    pub grid_dt_start: f64,
    pub tries: Vec<Try>,
    pub cells: Vec<Cell>,
}

const MAX_HALVINGS: u32 = 6;

pub fn sweep(opts: &mut SweepOptions<'_>, grid: &StabilityGrid) -> Result<Stability> {
    super::check_dts(&[grid.dt_start])?;
    if grid.gammas.is_empty() || grid.gammas.iter().any(|g| !(g.is_finite() && *g >= 0.0)) {
        return Err(Error::input("--gamma", format!("{:?}", grid.gammas), "give friction coefficients γ ≥ 0"));
    }
    if grid.a_values.is_empty() || grid.a_values.iter().any(|a| !a.is_finite()) {
        return Err(Error::input("--a", format!("{:?}", grid.a_values), "give finite repulsion parameters a"));
    }
    if !(grid.time.is_finite() && grid.time > 0.0) {
        return Err(Error::input("--stability-time", grid.time.to_string(), "must be a positive time"));
    }
    let base = crate::case::load(&opts.case, &opts.sets)?;
    let kt0 = base.case.system.kt;
    // The pairs the map varies: a and γ of dpd, γ of dpd-tstat.
    let varied: Vec<(usize, bool)> = base
        .pairs
        .iter()
        .enumerate()
        .filter_map(|(k, p)| match p.physics {
            PairPhysics::Dpd(_) => Some((k, true)),
            PairPhysics::DpdTstat(_) => Some((k, false)),
            _ => None,
        })
        .collect();
    if !varied.iter().any(|v| v.1) {
        return Err(Error::input(
            &base.file,
            "pair",
            "the stability map varies a and γ of the case's `dpd` pairs, and this case has none",
        ));
    }
    let (dir, moved) = OutputDir::acquire(&opts.out, &FILES, !opts.resume)?;
    if let Some(m) = moved {
        log::warn!("{}: an earlier map's tables were moved to {}", opts.out.display(), m.display());
    }
    let run_pool = pool(opts.threads)?;
    let mut st = Stability { kt0, grid_dt_start: grid.dt_start, tries: Vec::new(), cells: Vec::new() };
    let n_cells = opts.integrators.len() * grid.gammas.len() * grid.a_values.len();
    let integrators = opts.integrators.clone();
    // Progress counts tries (a cell takes a handful).
    let per_cell = 6u64;
    let total = n_cells as u64 * per_cell;
    let mut cell_no = 0u64;
    for i in &integrators {
        for &a in &grid.a_values {
            for &gamma in &grid.gammas {
                let mut cell = Cell {
                    integrator: *i,
                    gamma,
                    a,
                    dt_stable: None,
                    kt: (f64::NAN, f64::NAN),
                    dt_unstable: None,
                    refused: None,
                };
                let mut dt = grid.dt_start;
                let mut halvings = 0;
                let mut doublings = 0;
                let mut tries = 0u64;
                loop {
                    let name = format!("{}-g{gamma}-a{a}-dt{dt}", super::scheme_stem(i));
                    let label = format!("{} γ={gamma} a={a} dt={dt}", i.name());
                    let steps = steps_for(grid.time, dt).max(100);
                    let file = base.file.clone();
                    let rc = load_point(opts, &label, |t| {
                        set_integrator(t, &file, i, dt, steps, steps / 5, steps)?;
                        t.remove("observe");
                        let Some(toml::Value::Array(pairs)) = t.get_mut("pair") else {
                            return Err(Error::input(&file, "pair", "must be an array of tables ([[pair]])"));
                        };
                        for &(k, has_a) in &varied {
                            if let Some(toml::Value::Table(p)) = pairs.get_mut(k) {
                                p.insert("gamma".into(), gamma.into());
                                if has_a {
                                    p.insert("a".into(), a.into());
                                }
                            }
                        }
                        Ok(())
                    });
                    let rc = match rc {
                        Ok(rc) => rc,
                        Err(Error::Input { message, .. }) => {
                            // A Δt the case refuses ends the doubling like a blow-up.
                            st.tries.push(Try {
                                integrator: *i,
                                gamma,
                                a,
                                dt,
                                status: "refused".into(),
                                unstable_step: None,
                                message,
                                kt: (f64::NAN, f64::NAN),
                            });
                            cell.refused = Some(dt);
                            break;
                        }
                        Err(e) => return Err(e),
                    };
                    let done = cell_no * per_cell + tries.min(per_cell - 1);
                    let pr = run_point(
                        &rc,
                        &dir.path().join("stability").join(&name),
                        opts,
                        &run_pool,
                        &label,
                        done,
                        total,
                    )?;
                    tries += 1;
                    let v = &pr.summary;
                    let status = v["status"].as_str().unwrap_or("error").to_string();
                    let kt = estimate(&v["observables"]["temperature"]);
                    st.tries.push(Try {
                        integrator: *i,
                        gamma,
                        a,
                        dt,
                        unstable_step: unstable_step(v),
                        message: v["message"].as_str().unwrap_or("").to_string(),
                        status: status.clone(),
                        kt,
                    });
                    if status == "ok" {
                        if cell.dt_stable.is_none_or(|d| dt > d) {
                            cell.dt_stable = Some(dt);
                            cell.kt = kt;
                        }
                        // Stable below the start after halvings: the limit is found.
                        if halvings > 0 || doublings >= grid.max_doublings {
                            break;
                        }
                        dt *= 2.0;
                        doublings += 1;
                    } else {
                        if cell.dt_unstable.is_none_or(|d| dt < d) {
                            cell.dt_unstable = Some(dt);
                        }
                        if cell.dt_stable.is_some() || halvings >= MAX_HALVINGS {
                            break;
                        }
                        dt /= 2.0;
                        halvings += 1;
                    }
                }
                st.cells.push(cell);
                cell_no += 1;
                write_all(dir.path(), &st, grid)?;
            }
        }
    }
    Ok(st)
}

fn write_all(dir: &std::path::Path, st: &Stability, grid: &StabilityGrid) -> Result<()> {
    let mut csv = "integrator,gamma,a,dt,status,unstable_step,kt,kt_stderr,message\n".to_string();
    for t in &st.tries {
        csv += &format!(
            "{},{},{},{},{},{},{},{},\"{}\"\n",
            t.integrator.name(),
            t.gamma,
            t.a,
            t.dt,
            t.status,
            t.unstable_step.map_or(String::new(), |s| s.to_string()),
            num(t.kt.0),
            num(t.kt.1),
            t.message.replace('"', "'")
        );
    }
    write_table(dir, "stability.csv", &csv)?;
    write_table(dir, "stability.md", &markdown(st, grid))?;
    if let Err(e) = super::plot::stability_map(&dir.join("stability.png"), st, grid) {
        log::warn!("{}: plot not drawn: {e}", dir.join("stability.png").display());
    }
    Ok(())
}

/// "0.08 (kT 1.05)", "< 0.0002", or "≥ 1.28 (…)".
pub(super) fn cell_text(c: &Cell, kt0: f64) -> String {
    match (c.dt_stable, c.refused) {
        (None, Some(r)) => format!("refused at {}", sig(r, 3)),
        (None, None) => format!("< {}", sig(c.dt_unstable.unwrap_or(f64::NAN), 3)),
        (Some(dt), _) => {
            let ge = if c.dt_unstable.is_none() && c.refused.is_none() { "≥ " } else { "" };
            let err = 100.0 * (c.kt.0 - kt0) / kt0;
            let refused = c.refused.map_or(String::new(), |r| format!("; refused at {}", sig(r, 3)));
            format!("{ge}{} (kT {:+.1} %{refused})", sig(dt, 3), err)
        }
    }
}

fn markdown(st: &Stability, grid: &StabilityGrid) -> String {
    let mut s = format!(
        "# Stability map\n\nLargest stable Δt (doubling from {}, {} time units per try) and the kinetic temperature's error \
         there, per integrator; rows a, columns γ. \"<\": unstable even at the smallest Δt tried; \"≥\": stable up to the \
         last doubling; \"refused\": a Δt the case's own time-step limits refuse ended the doubling.\n",
        st.grid_dt_start, grid.time
    );
    let names = super::scheme_names(st.cells.iter().map(|c| c.integrator.name()));
    for n in names {
        s += &format!("\n## {n}\n\n| a \\ γ |");
        for g in &grid.gammas {
            s += &format!(" {g} |");
        }
        s += &format!("\n|---|{}\n", "---|".repeat(grid.gammas.len()));
        for &a in &grid.a_values {
            s += &format!("| {a} |");
            for &g in &grid.gammas {
                let text = st
                    .cells
                    .iter()
                    .find(|c| c.integrator.name() == n && c.a == a && c.gamma == g)
                    .map_or("–".to_string(), |c| cell_text(c, st.kt0));
                s += &format!(" {text} |");
            }
            s += "\n";
        }
    }
    s
}
