//! `fluctus export-lammps CASE`: a LAMMPS deck (and a data file when the
//! case starts from one) that runs the case's physics in LAMMPS, where
//! LAMMPS can; what it cannot is refused naming the case key and why.
//!
//! The deck is in `units lj` with the case's own numbers (T = kT, the box
//! from 0 to L), so that `import-lammps` of it gives back the case's
//! system, species (named by `labelmap atom`), pairs, integrator and outputs.
//!
//! | fluctus | LAMMPS |
//! |---|---|
//! | `dpd` (s = 2) | `pair_style dpd`, `pair_coeff I J a γ r_c` |
//! | `dpd` (s ≠ 2), `dpd-ext` | `dpd/ext`, `pair_coeff I J a γ∥ γ⊥ s∥ s⊥ r_c` (s∥ = s/2, γ⊥ = 0) |
//! | `dpd-tstat`, `dpd-ext-tstat` | `dpd/tstat T T r_c seed`, `dpd/ext/tstat` |
//! | `lj`, `wca` | `lj/cut` (+ `pair_modify shift yes`) |
//! | `sdpd` (Lucy, Tait γ = 7, no background pressure, ζ = 0, general, continuity) | `sdpd/taitwater/isothermal T η seed`, `pair_coeff I J ρ0 c0 h`, `fix sph` |
//! | `vv` | `fix nve` |
//! | `gw-vv` λ (DPD) | `atom_style mdpd`, `fix mvv/dpd λ` |
//! | `gw-vv` λ = 1 (SDPD) | `fix sph` |
//! | `shardlow` | `atom_style dpd`, `pair_style dpd/fdt`, `fix shardlow` + `fix nve` |
//! | random fill (`count`, `number_density`) | `create_atoms K random N seed NULL` |
//! | `lattice = "sc"`, `spacing = a` | `lattice sc a⁻³ origin 0.5 0.5 0.5` (sites at (i + ½) a), `create_atoms K box` |
//! | `from` (data file) | `read_data` of a copy |
//! | `output.thermo_every`, `dump_every` | `thermo N`, `dump … custom N … id type x y z vx vy vz ix iy iz` |
//! | `integrator.equilibration` E of `steps` S | `run E` then `run S − E` |
//!
//! Refused: bodies, accelerations, body contact, other integrators,
//! uniform noise, SPH without noise, SDPD forms LAMMPS lacks, species with
//! different masses inside one LAMMPS type (none: one type per species).
//! `[[observe]]` entries are noted (LAMMPS has its own computes).

use crate::case::{IntegratorKind, PairPhysics, ResolvedCase};
use crate::error::{Error, Result};
use crate::noise::NoiseKind;
use std::fmt::Write as _;

/// An exported deck: its text and, when the case starts from a data file,
/// that file's text (to write beside the deck as `data_name`).
#[derive(Clone, Debug)]
pub struct Export {
    pub deck: String,
    pub data: Option<String>,
    pub notes: Vec<String>,
}

/// The deck of `rc`; `data_name` is the data file's name beside it.
pub fn export(rc: &ResolvedCase, data_name: &str) -> Result<Export> {
    let c = &rc.case;
    let f = rc.file.as_str();
    let refuse = |key: &str, why: &str| Err(Error::input(f, key, format!("LAMMPS cannot run this: {why}")));
    if !c.body.is_empty() {
        return refuse("body", "rigid bodies of frozen sites are not exported (LAMMPS's fix rigid/meso differs)");
    }
    if !c.acceleration.is_empty() {
        return refuse("acceleration", "body forces are not exported");
    }
    if c.body_contact.is_some() {
        return refuse("body_contact", "no bodies are exported");
    }
    let mut notes = Vec::new();
    if !c.observe.is_empty() {
        notes.push("[[observe]] entries are not exported: LAMMPS measures with its own computes".to_string());
    }
    let kt = c.system.kt;
    let seed = c.system.seed.max(1);
    let ns = c.particles.len();
    let sph = rc.pairs.iter().any(|p| p.physics.sph().is_some());
    // Pair sub-styles and coefficient lines.
    let mut styles: Vec<(String, String)> = Vec::new(); // (name, global args)
    let mut coeffs: Vec<(String, String)> = Vec::new(); // (style, "I J args")
    let mut lj_shift: Option<bool> = None;
    let rcut = rc.max_cutoff();
    let ty = |name: &str| rc.species_index(name).map(|s| s + 1).unwrap_or(0);
    for (n, p) in rc.pairs.iter().enumerate() {
        let key = |k: &str| format!("pair.{n}.{k}");
        let (i, j) = {
            let (a, b) = (ty(&p.between[0]), ty(&p.between[1]));
            (a.min(b), a.max(b))
        };
        let mut add = |style: &str, global: String, args: String| {
            if !styles.iter().any(|s| s.0 == style) {
                styles.push((style.to_string(), global));
            }
            coeffs.push((style.to_string(), format!("{i} {j} {args}")));
        };
        let gaussian = |noise: NoiseKind, k: &str| -> Result<()> {
            if noise == NoiseKind::Uniform {
                return Err(Error::input(f, key(k), "LAMMPS cannot run this: LAMMPS draws Gaussian noise only"));
            }
            Ok(())
        };
        let shardlow = c.integrator.kind == IntegratorKind::Shardlow;
        match &p.physics {
            PairPhysics::Dpd(d) => {
                gaussian(d.noise, "noise")?;
                if d.s == 2.0 {
                    let style = if shardlow { "dpd/fdt" } else { "dpd" };
                    add(
                        style,
                        format!("{} {} {seed}", g(kt), g(rcut)),
                        format!("{} {} {}", g(d.a), g(d.gamma), g(d.cutoff)),
                    );
                } else {
                    add(
                        "dpd/ext",
                        format!("{} {} {seed}", g(kt), g(rcut)),
                        format!("{} {} 0 {} 1 {}", g(d.a), g(d.gamma), g(d.s / 2.0), g(d.cutoff)),
                    );
                }
            }
            PairPhysics::DpdTstat(d) => {
                gaussian(d.noise, "noise")?;
                if d.s == 2.0 {
                    add(
                        "dpd/tstat",
                        format!("{0} {0} {1} {seed}", g(kt), g(rcut)),
                        format!("{} {}", g(d.gamma), g(d.cutoff)),
                    );
                } else {
                    add(
                        "dpd/ext/tstat",
                        format!("{0} {0} {1} {seed}", g(kt), g(rcut)),
                        format!("{} 0 {} 1 {}", g(d.gamma), g(d.s / 2.0), g(d.cutoff)),
                    );
                }
            }
            PairPhysics::DpdExt(d) => {
                gaussian(d.noise, "noise")?;
                add(
                    "dpd/ext",
                    format!("{} {} {seed}", g(kt), g(rcut)),
                    format!(
                        "{} {} {} {} {} {}",
                        g(d.a),
                        g(d.gamma_parallel),
                        g(d.gamma_perpendicular),
                        g(d.s_parallel),
                        g(d.s_perpendicular),
                        g(d.cutoff)
                    ),
                );
            }
            PairPhysics::DpdExtTstat(d) => {
                gaussian(d.noise, "noise")?;
                add(
                    "dpd/ext/tstat",
                    format!("{0} {0} {1} {seed}", g(kt), g(rcut)),
                    format!(
                        "{} {} {} {} {}",
                        g(d.gamma_parallel),
                        g(d.gamma_perpendicular),
                        g(d.s_parallel),
                        g(d.s_perpendicular),
                        g(d.cutoff)
                    ),
                );
            }
            PairPhysics::Lj(l) => {
                if lj_shift.is_some_and(|s| s != l.shift) {
                    return Err(Error::input(
                        f,
                        key("shift"),
                        "LAMMPS cannot run this: pair_modify shift is one flag for every lj/cut pair",
                    ));
                }
                lj_shift = Some(l.shift);
                add("lj/cut", g(rcut), format!("{} {} {}", g(l.epsilon), g(l.sigma), g(l.cutoff)));
            }
            PairPhysics::Wca(l) => {
                if lj_shift == Some(false) {
                    return Err(Error::input(
                        f,
                        key("model"),
                        "LAMMPS cannot run this: wca needs pair_modify shift yes, another lj pair has it off",
                    ));
                }
                lj_shift = Some(true);
                add("lj/cut", g(rcut), format!("{} {} {}", g(l.epsilon), g(l.sigma), g(p.physics.cutoff())));
            }
            PairPhysics::Sph(_) => {
                return Err(Error::input(
                    f,
                    key("model"),
                    "LAMMPS cannot run this: deterministic SPH (LAMMPS's sph/taitwater has artificial viscosity instead)",
                ));
            }
            PairPhysics::Sdpd(s) => {
                use crate::eos::EosKind;
                use crate::kernel::KernelKind;
                use crate::sph::{DensityMode, ViscousForm};
                let bad = |k: &str, why: &str| {
                    Err(Error::input(f, key(k), format!("LAMMPS cannot run this: sdpd/taitwater/isothermal has {why}")))
                };
                if s.kernel != KernelKind::Lucy {
                    return bad("kernel", "the Lucy kernel only");
                }
                if s.eos != EosKind::Tait || s.tait_gamma != 7.0 || s.background_pressure != 0.0 {
                    return bad("eos", "the Tait equation with gamma = 7 and no background pressure only");
                }
                if s.zeta != 0.0 {
                    return bad("zeta", "no bulk viscosity");
                }
                if s.viscous_form != ViscousForm::General {
                    return bad("viscous_form", "the general (Español–Revenga) form only");
                }
                if s.density != DensityMode::Continuity {
                    return bad("density", "the continuity density only (fix sph)");
                }
                gaussian(s.noise, "noise")?;
                add(
                    "sdpd/taitwater/isothermal",
                    format!("{} {} {seed}", g(kt), g(s.eta)),
                    format!("{} {} {}", g(s.rho0), g(s.c0), g(s.h)),
                );
            }
        }
    }
    // Atom style and time integration.
    let it = &c.integrator;
    let (atom_style, fixes): (&str, Vec<String>) = match (it.kind, sph) {
        (IntegratorKind::Vv, false) => ("atomic", vec!["fix 1 all nve".into()]),
        (IntegratorKind::GwVv, true) if it.lambda == Some(1.0) => ("sph", vec!["fix 1 all sph".into()]),
        (IntegratorKind::GwVv, false) => ("mdpd", vec![format!("fix 1 all mvv/dpd {}", g(it.lambda.unwrap_or(0.5)))]),
        (IntegratorKind::Shardlow, false) => ("dpd", vec!["fix 1 all shardlow".into(), "fix 2 all nve".into()]),
        (k, _) => {
            let name = serde_json::to_value(k).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
            let why = if sph {
                "SDPD runs in LAMMPS with fix sph, which is gw-vv with lambda = 1"
            } else {
                "LAMMPS has no such integrator"
            };
            return Err(Error::input(f, "integrator.kind", format!("LAMMPS cannot run \"{name}\": {why}")));
        }
    };
    // The deck.
    let mut d = format!("# LAMMPS deck exported by fluctus {} from {f}.\n", env!("CARGO_PKG_VERSION"));
    d += "# LAMMPS's noise differs from fluctus's (one stateful generator per rank): compare statistics\n# (fluctus compare log.lammps RUN_DIR), not trajectories.\n";
    for n in &notes {
        let _ = writeln!(d, "# note: {n}");
    }
    let dim = c.system.dimension;
    let l = &c.system.box_;
    let _ = writeln!(
        d,
        "units           lj\ndimension       {dim}\nboundary        p p p\natom_style      {atom_style}\ncomm_modify     vel yes\nnewton          on"
    );
    let from = (0..ns).find_map(|s| rc.data_of(s).map(|x| x.0));
    let mut data = None;
    if let Some(df) = from {
        let mut df = df.clone();
        // The case's box from 0 (the data file's positions were shifted by lo).
        for a in &mut df.atoms {
            for k in 0..3 {
                a.x[k] -= df.lo[k];
            }
        }
        df.hi = std::array::from_fn(|k| df.hi[k] - df.lo[k]);
        df.lo = [0.0; 3];
        if dim == 2 {
            df.lo[2] = -0.5;
            df.hi[2] = 0.5;
        }
        // Types: the case's (ResolvedCase::atom_types); extra types for placed species.
        df.types = rc.atom_types().into_iter().max().unwrap_or(1).max(df.types);
        data = Some(df.to_text(&format!("LAMMPS data file exported by fluctus from {f}")));
        let _ = writeln!(d, "read_data       {data_name}");
    } else {
        let zr = if dim == 2 { "-0.5 0.5".to_string() } else { format!("0 {}", g(l[2])) };
        let _ = writeln!(d, "region          box block 0 {} 0 {} {zr} units box", g(l[0]), g(l[1]));
        let _ = writeln!(d, "create_box      {ns} box");
    }
    let types = rc.atom_types();
    let labels: Vec<String> =
        c.particles.iter().zip(&types).map(|(p, t)| format!("{t} {}", label(&p.species))).collect();
    let _ = writeln!(d, "labelmap        atom {}", labels.join(" "));
    for (s, p) in c.particles.iter().enumerate() {
        let t = types[s];
        let _ = writeln!(d, "mass            {t} {}", g(p.mass));
        if p.from.is_some() {
            continue;
        }
        if let Some(a) = p.lattice.map(|_| p.spacing.unwrap_or(1.0)) {
            let style = if dim == 2 { "sq" } else { "sc" };
            let origin = if dim == 2 { "0.5 0.5 0.0" } else { "0.5 0.5 0.5" };
            let _ = writeln!(d, "lattice         {style} {} origin {origin}", g(a.powi(-(dim as i32))));
            let _ = writeln!(d, "create_atoms    {t} box");
        } else {
            let n = rc.species_count(s);
            let _ = writeln!(d, "create_atoms    {t} random {n} {} NULL", seed + s as u64 + 1);
        }
    }
    if sph {
        let rho0 = rc.pairs.iter().find_map(|p| p.physics.sph().map(|x| x.0.rho0)).unwrap_or(1.0);
        let _ = writeln!(d, "set             group all sph/rho {}", g(rho0));
    }
    if styles.len() == 1 {
        let _ = writeln!(d, "pair_style      {} {}", styles[0].0, styles[0].1);
    } else {
        let all: Vec<String> = styles.iter().map(|(n, a)| format!("{n} {a}")).collect();
        let _ = writeln!(d, "pair_style      hybrid/overlay {}", all.join(" "));
    }
    for (style, line) in &coeffs {
        if styles.len() == 1 {
            let _ = writeln!(d, "pair_coeff      {line}");
        } else {
            let w: Vec<&str> = line.splitn(3, ' ').collect();
            let _ = writeln!(d, "pair_coeff      {} {} {style} {}", w[0], w[1], w.get(2).unwrap_or(&""));
        }
    }
    if lj_shift == Some(true) {
        let _ = writeln!(d, "pair_modify     shift yes");
    }
    let _ = writeln!(d, "velocity        all create {} {} dist gaussian mom yes", g(kt), seed + 99);
    let _ = writeln!(d, "neighbor        0.3 bin\nneigh_modify    every 1 delay 0 check yes");
    let _ = writeln!(d, "timestep        {}", g(it.dt));
    for x in &fixes {
        let _ = writeln!(d, "{x}");
    }
    if c.output.dump_every > 0 {
        let _ = writeln!(
            d,
            "dump            1 all custom {} dump.lammpstrj id type x y z vx vy vz ix iy iz",
            c.output.dump_every
        );
    }
    let _ = writeln!(d, "thermo_style    custom step time temp press");
    let _ = writeln!(d, "thermo          {}", c.output.thermo_every);
    if it.equilibration > 0 {
        let _ = writeln!(d, "run             {}", it.equilibration);
    }
    let _ = writeln!(d, "run             {}", it.steps - it.equilibration);
    if c.neighbour.skin.is_some() {
        notes.push("neighbour.skin is fluctus's; the deck uses LAMMPS's neighbor 0.3 bin".into());
    }
    Ok(Export { deck: d, data, notes })
}

/// A number in its shortest exact form (so that import reads back the same f64).
fn g(x: f64) -> String {
    if x.fract() == 0.0 && x.abs() < 1e15 { format!("{}", x as i64) } else { format!("{x:?}") }
}

/// A species name as a LAMMPS type label (no spaces, not starting with a digit).
fn label(s: &str) -> String {
    let t: String = s.chars().map(|c| if c.is_whitespace() || c == '#' { '_' } else { c }).collect();
    if t.chars().next().is_some_and(|c| c.is_ascii_digit()) { format!("s{t}") } else { t }
}
