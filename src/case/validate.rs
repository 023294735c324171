//! Checks of a resolved case beyond its types: ranges, combinations, the
//! time step against the case's own time scales, the observables' sampling.

use super::*;
use crate::error::{Error, Result};
use crate::noise::COUNTER_FIELD_LIMIT;

/// Checks `integrator.dt` against the SPH/SDPD limits: a warning per limit
/// exceeded, an input error above [`DT_REFUSE_FACTOR`] times the smallest
/// (unless the pair sets `allow_large_dt = true`).
pub fn check_time_step(rc: &ResolvedCase, max_accel: Option<f64>) -> Result<Vec<String>> {
    let dt = rc.case.integrator.dt;
    let mut warnings = Vec::new();
    for (n, p) in rc.pairs.iter().enumerate() {
        let Some((spec, _)) = p.physics.sph() else { continue };
        let limits = spec.time_step_limits(max_accel);
        let list: Vec<String> = limits.iter().map(|l| format!("{} {} = {:.4e}", l.name, l.formula, l.value)).collect();
        let min = limits.iter().map(|l| l.value).fold(f64::INFINITY, f64::min);
        if dt > DT_REFUSE_FACTOR * min && !spec.allow_large_dt {
            return Err(Error::input(
                &rc.file,
                "integrator.dt",
                format!(
                    "{dt} is more than {DT_REFUSE_FACTOR}× the smallest time-step limit of pair.{n} ({min:.4e}): {}; reduce dt, or set pair.{n}.allow_large_dt = true to run anyway",
                    list.join("; ")
                ),
            ));
        }
        for l in limits.iter().filter(|l| dt > l.value) {
            warnings.push(format!(
                "integrator.dt = {dt} is above the {} limit of pair.{n}: {} = {:.4e}",
                l.name, l.formula, l.value
            ));
        }
    }
    Ok(warnings)
}

/// The largest a Δt²/m at which every integrator ran stable in the
/// stability map of the standard fluid (`fluctus sweep --stability`, README
/// "Stability map": γ ∈ {0.1, 4.5, 45, 450}, a ∈ {25, 100}); at the next
/// doubling, 0.64, vv and gw-vv always blew up and the splitting schemes
/// sometimes; all blew up by 2.56.
pub const A_DT2_HELD: f64 = 0.16;

pub(crate) fn validate(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    system(rc)?;
    particles(rc)?;
    bodies(rc)?;
    body_contact(rc)?;
    accelerations(rc)?;
    pairs(rc)?;
    warn_unpaired(rc)?;
    integrator(rc)?;
    flows(rc)?;
    warn_sph(rc)?;
    let n = rc.particle_count();
    if n < 2 {
        return err("particles", format!("the case creates {n} particle(s); at least 2 are needed"));
    }
    validate_observe(rc)?;
    if n >= u32::MAX as u64 {
        return err("particles", format!("the case creates {n} particles; at most 2^32 − 1 are supported"));
    }
    Ok(())
}

/// The system: dimension, box, kT, seed.
fn system(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    if s.dimension != 2 && s.dimension != 3 {
        return err("system.dimension", format!("must be 2 or 3 (got {})", s.dimension));
    }
    if s.box_.len() != s.dimension {
        return err(
            "system.box",
            format!("must have {} edge lengths, one per dimension (got {})", s.dimension, s.box_.len()),
        );
    }
    if let Some(l) = s.box_.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
        return err("system.box", format!("edge lengths must be finite and > 0 (got {l})"));
    }
    if !(s.kt.is_finite() && s.kt >= 0.0) {
        return err("system.kT", format!("must be ≥ 0 (got {})", s.kt));
    }
    if s.seed >= COUNTER_FIELD_LIMIT {
        return err("system.seed", format!("must be an integer 0 ≤ seed < 2^48 (got {})", s.seed));
    }
    Ok(())
}

/// The species: names, masses, and one way of placing each.
fn particles(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    if c.particles.is_empty() {
        return err("particles", "at least one [[particles]] species is required".into());
    }
    for (n, p) in c.particles.iter().enumerate() {
        let k = |x: &str| format!("particles.{n}.{x}");
        if p.species.trim().is_empty() || p.species.chars().any(|c| c.is_control()) {
            return err(&k("species"), format!("must be a name (got {:?})", p.species));
        }
        if c.particles[..n].iter().any(|q| q.species == p.species) {
            return err(&k("species"), format!("species `{}` is defined twice", p.species));
        }
        if !(p.mass.is_finite() && p.mass > 0.0) {
            return err(&k("mass"), format!("must be > 0 (got {})", p.mass));
        }
        let ways = p.number_density.is_some() as u8
            + p.count.is_some() as u8
            + p.lattice.is_some() as u8
            + p.from.is_some() as u8;
        if ways != 1 {
            return err(
                &k("number_density"),
                "give exactly one of number_density, count, lattice (with spacing), or from (a LAMMPS data file)"
                    .into(),
            );
        }
        if p.from.is_none() && (p.lammps_type.is_some() || p.atom_style.is_some()) {
            return err(
                &k(if p.lammps_type.is_some() { "type" } else { "atom_style" }),
                "only allowed with from".into(),
            );
        }
        if p.from.is_some() && scene::body_entry_of(rc, n).is_some() {
            return err(&k("from"), "the sites of a body are placed by the body, not read from a data file".into());
        }
        if let Some(rho) = p.number_density
            && !(rho.is_finite() && rho > 0.0)
        {
            return err(&k("number_density"), format!("must be > 0 (got {rho})"));
        }
        if p.count == Some(0) {
            return err(&k("count"), "must be ≥ 1".into());
        }
        if p.lattice.is_some() {
            match p.spacing {
                Some(a) if a.is_finite() && a > 0.0 => {}
                Some(a) => return err(&k("spacing"), format!("must be > 0 (got {a})")),
                None => return err(&k("spacing"), "required with lattice".into()),
            }
            if scene::body_entry_of(rc, n).is_some() {
                // The sites of a body: a lattice centred on each body (`bodies`).
                continue;
            }
            let a = p.spacing.unwrap_or(1.0);
            for (axis, &l) in s.box_.iter().enumerate() {
                let m = l / a;
                if m.round() < 1.0 || (m - m.round()).abs() > 1e-9 * m.max(1.0) {
                    return err(
                        &k("spacing"),
                        format!(
                            "must divide every box edge (edge {axis} is {l}, {l}/{a} = {m:.6}); choose a spacing L/n"
                        ),
                    );
                }
            }
            if let Some(q) = (0..n).find(|&q| c.particles[q].lattice.is_some() && scene::body_entry_of(rc, q).is_none())
            {
                return err(
                    &k("lattice"),
                    format!(
                        "particles.{q} is already on a lattice; two lattices would put particles on the same sites (place the others with number_density or count)"
                    ),
                );
            }
        } else if p.spacing.is_some() {
            return err(&k("spacing"), "only allowed with lattice".into());
        }
    }
    Ok(())
}

/// The rigid bodies: their species, shapes, centres, motion, the scene
/// placeable, an integrator that moves them.
fn bodies(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    if c.body.is_empty() {
        return Ok(());
    }
    let d = c.system.dimension;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
    let shortest = c.system.box_.iter().copied().fold(f64::INFINITY, f64::min);
    for (n, b) in c.body.iter().enumerate() {
        let k = |x: &str| format!("body.{n}.{x}");
        let Some(s) = rc.species_index(&b.species) else {
            let names: Vec<&str> = c.particles.iter().map(|p| p.species.as_str()).collect();
            return err(
                &k("species"),
                format!(
                    "unknown species `{}`: the sites are a [[particles]] species (defined are {})",
                    b.species,
                    names.join(", ")
                ),
            );
        };
        let sp = &c.particles[s];
        let ps = |x: &str| format!("particles.{s}.{x}");
        if sp.count.is_some() {
            return err(
                &ps("count"),
                format!(
                    "species `{}` is the sites of body.{n}: give its site density inside the body as number_density (random sites) or lattice = \"sc\" with spacing",
                    b.species
                ),
            );
        }
        if sp.initial_flow.is_some() {
            return err(
                &ps("initial_flow"),
                format!("species `{}` is the sites of body.{n}, which move with the body", b.species),
            );
        }
        match b.shape {
            BodyShape::Sphere => {
                if !(b.radius.is_finite() && b.radius > 0.0 && 2.0 * b.radius < shortest) {
                    return err(
                        &k("radius"),
                        format!(
                            "shape = \"sphere\" needs a radius > 0 with the diameter below the shortest box edge, {shortest} (got {})",
                            b.radius
                        ),
                    );
                }
                for (key, given) in [("axis", b.axis.is_some()), ("thickness", b.thickness.is_some())] {
                    if given {
                        return err(&k(key), "only for shape = \"slab\" (a wall)".into());
                    }
                }
            }
            BodyShape::Slab => {
                if b.radius != 0.0 {
                    return err(&k("radius"), "a slab has no radius: give its thickness (and axis)".into());
                }
                let axis = b.normal(d);
                if axis >= d {
                    return err(
                        &k("axis"),
                        format!("must be one of the {d} axes of a {d}-D box (x, y{})", if d == 3 { ", z" } else { "" }),
                    );
                }
                let l = c.system.box_[axis];
                match b.thickness {
                    Some(t) if t.is_finite() && t > 0.0 && t < l => {}
                    t => {
                        return err(
                            &k("thickness"),
                            format!(
                                "a slab needs a thickness > 0 and below the box edge along its axis, {l} (got {})",
                                t.map_or_else(|| "none".to_string(), |t| t.to_string())
                            ),
                        );
                    }
                }
                if b.count.is_some() {
                    return err(
                        &k("count"),
                        "walls are not placed at random: give centers (the axis component places the wall)".into(),
                    );
                }
                match b.motion {
                    BodyMotion::Free => {
                        return err(
                            &k("motion"),
                            "a wall spans the periodic box and cannot move freely: use \"fixed\", or \"moving\" with a velocity in its plane".into(),
                        );
                    }
                    BodyMotion::Moving => {
                        if b.velocity.as_ref().is_some_and(|v| v.get(axis).is_some_and(|x| *x != 0.0)) {
                            return err(
                                &k("velocity"),
                                "a wall moves in its plane: the component along its axis must be 0".into(),
                            );
                        }
                        if b.angular_velocity.as_ref().is_some_and(|w| w.iter().any(|x| *x != 0.0)) {
                            return err(&k("angular_velocity"), "a wall does not rotate (it spans the box)".into());
                        }
                    }
                    BodyMotion::Fixed => {}
                }
            }
        }
        match (b.centers.is_empty(), b.count) {
            (false, None) => {}
            (true, Some(m)) if m >= 1 => {}
            (true, Some(_)) => return err(&k("count"), "must be ≥ 1".into()),
            _ => {
                return err(
                    &k("centers"),
                    "give exactly one of centers (a list of positions) or count (random centres)".into(),
                );
            }
        }
        for (m, x) in b.centers.iter().enumerate() {
            if x.len() != d || !finite(x) {
                return err(&k("centers"), format!("centre {m} must have {d} finite coordinates (got {x:?})"));
            }
        }
        if let Some(g) = b.gap {
            if b.count.is_none() {
                return err(&k("gap"), "only with count (random centres)".into());
            }
            if !(g.is_finite() && g >= 0.0) {
                return err(&k("gap"), format!("must be ≥ 0 (got {g})"));
            }
        }
        let moving = b.motion == BodyMotion::Moving;
        for (key, v, len) in
            [("velocity", &b.velocity, d), ("angular_velocity", &b.angular_velocity, if d == 2 { 1 } else { 3 })]
        {
            let Some(v) = v else { continue };
            if !moving {
                return err(&k(key), "only with motion = \"moving\"".into());
            }
            if v.len() != len || !finite(v) {
                return err(&k(key), format!("must have {len} finite components in {d}-D (got {v:?})"));
            }
        }
        if sp.lattice.is_none() {
            let rho = sp.number_density.unwrap_or(0.0);
            let vol = b.volume(&c.system.box_);
            if (rho * vol).round() < 1.0 {
                return err(
                    &ps("number_density"),
                    format!("{rho} sites per unit volume put no site in a body of volume {vol:.4}"),
                );
            }
        }
    }
    // What placing would cost, before placing anything: the sites, the
    // volume fraction random placement can reach, the number of bodies.
    let vol: f64 = c.system.box_.iter().product();
    let body_vol = |b: &BodySpec| b.volume(&c.system.box_);
    let mut sites = 0.0;
    let mut phi_random = 0.0;
    for (n, b) in c.body.iter().enumerate() {
        let sp = rc.species_index(&b.species).map(|s| &c.particles[s]);
        let per_body = match sp.and_then(|p| p.lattice.map(|_| p.spacing.unwrap_or(1.0))) {
            Some(h) => body_vol(b) / h.powi(d as i32) + 1.0,
            None => sp.and_then(|p| p.number_density).unwrap_or(0.0) * body_vol(b),
        };
        sites += per_body * b.bodies() as f64;
        if b.count.is_some() {
            phi_random += b.bodies() as f64 * body_vol(b) / vol;
            if b.bodies() > 20_000 {
                return err(
                    &format!("body.{n}.count"),
                    format!("{} random centres are more than 20000; give centers", b.bodies()),
                );
            }
        }
    }
    // Random sequential addition jams at φ ≈ 0.38 (3-D), 0.55 (2-D).
    let jam = if d == 2 { 0.5 } else { 0.35 };
    if phi_random > jam {
        return err(
            "body",
            format!(
                "the randomly placed bodies would fill a volume fraction of {phi_random:.3}, beyond the {jam} random placement reaches; give centers (e.g. a lattice of them)"
            ),
        );
    }
    let others: f64 = c
        .particles
        .iter()
        .enumerate()
        .filter(|(s, _)| scene::body_entry_of(rc, *s).is_none())
        .map(|(s, p)| match (p.count, p.number_density) {
            _ if p.from.is_some() => rc.species_count(s) as f64,
            (Some(n), _) => n as f64,
            (None, Some(rho)) => rho * vol,
            (None, None) => lattice_cells(&c.system.box_, p.spacing.unwrap_or(1.0)).iter().map(|&x| x as f64).product(),
        })
        .sum();
    if sites + others >= 0.5 * u32::MAX as f64 {
        return err(
            "particles",
            format!(
                "the case would place ≈ {:.3e} particles ({sites:.3e} of them body sites); at most 2^31 are supported with bodies",
                sites + others
            ),
        );
    }
    // Given centres must not overlap (random ones are placed apart).
    let centres: Vec<(usize, &Vec<f64>, &BodySpec)> =
        c.body.iter().enumerate().flat_map(|(n, b)| b.centers.iter().map(move |x| (n, x, b))).collect();
    for (a, (na, xa, ba)) in centres.iter().enumerate() {
        for (nb, xb, bb) in &centres[..a] {
            let off: Vec<f64> = xa
                .iter()
                .zip(xb.iter())
                .zip(&c.system.box_)
                .map(|((p, q), l)| {
                    let mut x = (p - q).rem_euclid(*l);
                    if x > 0.5 * l {
                        x -= l;
                    }
                    x
                })
                .collect();
            if !ba.clear_of(bb, &off, 0.0) {
                return err(
                    &format!("body.{na}.centers"),
                    format!(
                        "a body at {xa:?} overlaps the body of body.{nb} at {xb:?} (offset {off:?}; half-widths {} + {}{})",
                        ba.half_width(),
                        bb.half_width(),
                        if ba.shape == BodyShape::Slab && bb.shape == BodyShape::Slab && ba.normal(d) != bb.normal(d) {
                            "; walls of different axes always cross"
                        } else {
                            ""
                        }
                    ),
                );
            }
        }
    }
    let kind = c.integrator.kind;
    if !matches!(kind, IntegratorKind::Vv | IntegratorKind::GwVv) {
        let name = serde_json::to_value(kind).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        return err(
            "integrator.kind",
            format!(
                "\"{name}\" cannot move rigid bodies yet (its pair sweeps would kick body sites one by one): use \"vv\" or \"gw-vv\" with [[body]]"
            ),
        );
    }
    if let Err(e) = scene::census(rc) {
        return err("body", e);
    }
    Ok(())
}

/// `[body_contact]`: ε and σ positive and finite, the range within half
/// the box, every body with a surface (its bounce-back on).
fn body_contact(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let Some(bc) = &c.body_contact else { return Ok(()) };
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    if c.body.is_empty() {
        return err("body_contact", "there are no [[body]] entries for it to act between".into());
    }
    for (key, v) in [("epsilon", bc.epsilon), ("sigma", bc.sigma)] {
        if !(v.is_finite() && v > 0.0) {
            return err(&format!("body_contact.{key}"), format!("{v} is not allowed: give a positive finite number"));
        }
    }
    let range = bc.contact().range();
    let shortest = c.system.box_.iter().copied().fold(f64::INFINITY, f64::min);
    if range >= 0.5 * shortest {
        return err(
            "body_contact.sigma",
            format!(
                "the contact range 2^(1/6) sigma = {} must be below half the shortest box edge ({shortest})",
                if range < 1e6 { format!("{range:.4}") } else { format!("{range:.4e}") }
            ),
        );
    }
    if let Some(n) = c.body.iter().position(|b| !b.bounce_back) {
        return err(
            &format!("body.{n}.bounce_back"),
            "is false, but body_contact acts between the bodies' surfaces: set bounce_back = true (the default) or drop [body_contact]".into(),
        );
    }
    Ok(())
}

/// The body forces: species, components, axes.
fn accelerations(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let d = c.system.dimension;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    for (n, a) in c.acceleration.iter().enumerate() {
        let k = |x: &str| format!("acceleration.{n}.{x}");
        for sp in &a.species {
            if rc.species_index(sp).is_none() {
                let names: Vec<&str> = c.particles.iter().map(|p| p.species.as_str()).collect();
                return err(&k("species"), format!("unknown species `{sp}`: defined are {}", names.join(", ")));
            }
        }
        match a.kind {
            AccelerationKind::Constant => {
                match &a.g {
                    Amount::List(g) if g.len() == d && g.iter().all(|x| x.is_finite()) => {}
                    g => {
                        return err(
                            &k("g"),
                            format!("a constant acceleration is a vector of {d} finite components (got {g:?})"),
                        );
                    }
                }
                if a.flow.is_some() || a.across.is_some() {
                    return err(&k("flow"), "flow and across are for kind = \"reverse-poiseuille\"".into());
                }
            }
            AccelerationKind::ReversePoiseuille => {
                match &a.g {
                    Amount::Number(g) if g.is_finite() => {}
                    g => {
                        return err(
                            &k("g"),
                            format!(
                                "the reverse-Poiseuille g is one finite number, +g in one half of the box and −g in the other (got {g:?})"
                            ),
                        );
                    }
                }
                let (Some(flow), Some(across)) = (a.flow, a.across) else {
                    return err(&k("flow"), "kind = \"reverse-poiseuille\" needs flow (the direction of g) and across (the axis cut in halves): \"x\", \"y\" or \"z\"".into());
                };
                for (key, ax) in [("flow", flow), ("across", across)] {
                    if ax.index() >= d {
                        return err(&k(key), format!("{ax:?} is not an axis of a {d}-D box"));
                    }
                }
                if flow == across {
                    return err(
                        &k("across"),
                        "must differ from flow (the flow runs along one axis and varies across another)".into(),
                    );
                }
            }
        }
    }
    Ok(())
}

/// The pairs: known species, each spec's own checks, one SPH fluid, no force part twice on a species pair.
fn pairs(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    if rc.pairs.is_empty() {
        return err("pair", "at least one [[pair]] is required".into());
    }
    sph_pairs(rc)?;
    for (n, p) in rc.pairs.iter().enumerate() {
        let k = |x: &str| format!("pair.{n}.{x}");
        for sp in &p.between {
            if rc.species_index(sp).is_none() {
                let names: Vec<&str> = c.particles.iter().map(|p| p.species.as_str()).collect();
                return err(&k("between"), format!("unknown species `{sp}`: defined are {}", names.join(", ")));
            }
        }
        p.physics.validate(f, format!("pair.{n}"), s.dimension)?;
        // The same species pair may combine physics (e.g. wca + dpd-tstat) but
        // not hold the same part twice.
        for (m, q) in rc.pairs[..n].iter().enumerate() {
            let same = {
                let mut a = p.between.clone();
                let mut b = q.between.clone();
                a.sort();
                b.sort();
                a == b
            };
            if same && p.physics.parts().iter().any(|x| q.physics.parts().contains(x)) {
                return err(
                    &k("model"),
                    format!(
                        "species pair ({}, {}) already has this force part from pair.{m}",
                        p.between[0], p.between[1]
                    ),
                );
            }
        }
    }
    Ok(())
}

/// Warns of species pairs no `[[pair]]` names, except between body species
/// whose bodies cannot meet as free bodies: pairs inside one body are left
/// out anyway, and two bodies whose motion is imposed (held, moving) do
/// not need to feel each other.
fn warn_unpaired(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let bodies = |s: &str| c.body.iter().filter(|b| b.species == s).collect::<Vec<_>>();
    let is_body = |s: &str| !bodies(s).is_empty();
    for (a, pa) in c.particles.iter().enumerate() {
        for pb in &c.particles[a..] {
            if is_body(&pa.species) && is_body(&pb.species) {
                let mut of_both = bodies(&pa.species);
                if pb.species != pa.species {
                    of_both.extend(bodies(&pb.species));
                }
                let count: usize = of_both.iter().map(|b| b.bodies()).sum();
                let free = of_both.iter().any(|b| b.motion == super::schema::BodyMotion::Free);
                if count < 2 || !free {
                    continue;
                }
            }
            let named = rc.pairs.iter().any(|p| {
                (p.between[0] == pa.species && p.between[1] == pb.species)
                    || (p.between[1] == pa.species && p.between[0] == pb.species)
            });
            if !named {
                log::warn!(
                    "{f}: no [[pair]] between `{}` and `{}`: they do not interact and are not thermostatted against each other",
                    pa.species,
                    pb.species
                );
            }
        }
    }
    Ok(())
}

/// A number as a message shows it: plain where that is short, in exponent
/// form beyond (`1e300`, not three hundred digits).
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e9).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// The box against the cutoff, the integrator, the skin.
fn integrator(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    let rcut = rc.max_cutoff();
    if let Some((k, l)) = s.box_.iter().enumerate().find(|(_, l)| **l < 2.0 * rcut) {
        return err(
            "system.box",
            format!("edge {k} is {}, shorter than two cutoffs (2 × {}); make the box larger", Num(*l), Num(rcut)),
        );
    }
    let it = &c.integrator;
    if !(it.dt.is_finite() && it.dt > 0.0) {
        return err("integrator.dt", format!("must be > 0 (got {})", Num(it.dt)));
    }
    check_dt_scale(rc)?;
    if it.integrator().sweeps_pairs()
        && let Some(n) = rc.pairs.iter().position(|p| p.physics.sph().is_some())
    {
        let kind = serde_json::to_value(it.kind).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        return err(
            "integrator.kind",
            format!(
                "\"{kind}\" applies a pairwise DPD thermostat (models dpd and dpd-tstat) in sweeps of its own, but pair.{n} is SPH/SDPD, \
                 whose friction and noise act on the whole relative velocity as part of its force: use \"vv\" or \"gw-vv\""
            ),
        );
    }
    if it.integrator().sweeps_pairs()
        && let Some(n) = rc.pairs.iter().position(|p| p.physics.parts().contains(&crate::pair::spec::Part::TRANSVERSE))
    {
        let kind = serde_json::to_value(it.kind).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        return err(
            "integrator.kind",
            format!(
                "\"{kind}\" applies a central pairwise DPD thermostat in sweeps of its own, but pair.{n} ({}) has a transverse \
                 friction (gamma_perpendicular), which no splitting scheme here integrates: use \"vv\" or \"gw-vv\"",
                rc.pairs[n].physics.kind()
            ),
        );
    }
    it.check(f)?;
    if it.equilibration > it.steps {
        return err("integrator.equilibration", format!("must be ≤ steps ({}) (got {})", it.steps, it.equilibration));
    }
    if let Some(skin) = c.neighbour.skin
        && !(skin.is_finite() && skin >= 0.0)
    {
        return err("neighbour.skin", format!("must be ≥ 0 (got {skin})"));
    }
    Ok(())
}

/// The initial flows.
fn flows(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let err = |k: &str, m: String| Err(Error::input(f, k, m));
    for (n, p) in c.particles.iter().enumerate() {
        let k = |x: &str| format!("particles.{n}.{x}");
        match (&p.initial_flow, p.flow_amplitude) {
            (None, None) => {}
            (None, Some(_)) => return err(&k("flow_amplitude"), "only allowed with initial_flow".into()),
            (Some(InitialFlow::TaylorGreen), u) => {
                if s.dimension != 2 || (s.box_[0] - s.box_[1]).abs() > 1e-12 * s.box_[0] {
                    return err(&k("initial_flow"), "\"taylor-green\" needs a square 2-D box".into());
                }
                match u {
                    Some(u) if u.is_finite() => {}
                    _ => return err(&k("flow_amplitude"), "required with initial_flow: a finite U".into()),
                }
            }
        }
    }
    Ok(())
}

/// SPH/SDPD pairs are one force field over the whole case: every pair is
/// SPH/SDPD, all with one kernel and one density mode; a mixture (several
/// species or pairs; rigid bodies' sites are a species) uses summation
/// density, and every species has a pair with itself (its density's self
/// term and its equation of state).
fn sph_pairs(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let err = |k: String, m: String| Err(Error::input(f, k, m));
    let sph: Vec<(usize, &SphSpec)> =
        rc.pairs.iter().enumerate().filter_map(|(n, p)| p.physics.sph().map(|(s, _)| (n, s))).collect();
    let Some(&(n0, s0)) = sph.first() else { return Ok(()) };
    if let Some(n) = rc.pairs.iter().position(|p| p.physics.sph().is_none()) {
        return err(
            format!("pair.{n}.model"),
            format!(
                "`{}` cannot be combined with the SPH/SDPD pair.{n0} in this version (SPH/SDPD is one force field over all species): make every [[pair]] `sdpd` or `sph`",
                rc.pairs[n].physics.kind()
            ),
        );
    }
    for &(n, s) in &sph[1..] {
        if s.kernel != s0.kernel {
            return err(
                format!("pair.{n}.kernel"),
                format!(
                    "`{}`, but pair.{n0} uses `{}`: the SPH/SDPD pairs of a case share one kernel",
                    s.kernel, s0.kernel
                ),
            );
        }
        if s.density != s0.density {
            return err(
                format!("pair.{n}.density"),
                format!("`{}`, but pair.{n0} uses `{}`: one density mode for the case", s.density, s0.density),
            );
        }
    }
    if rc.pairs.len() == 1 && c.particles.len() == 1 {
        return Ok(());
    }
    if s0.density != crate::sph::DensityMode::Summation {
        return err(
            format!("pair.{n0}.density"),
            "an SPH/SDPD mixture (several species or pairs; rigid bodies' sites are a species of their own) needs density = \"summation\": the continuity density has no initial value per species".into(),
        );
    }
    for sp in &c.particles {
        let own = rc.pairs.iter().any(|p| p.between[0] == sp.species && p.between[1] == sp.species);
        if !own {
            return err(
                "pair".into(),
                format!(
                    "species `{0}` has no SPH/SDPD pair with itself: its density and pressure come from the ({0}, {0}) pair's kernel and equation of state; add a [[pair]] with between = [\"{0}\", \"{0}\"]",
                    sp.species
                ),
            );
        }
    }
    Ok(())
}

/// Warns of SPH continuity-density set-ups that are known to go wrong.
fn warn_sph(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let s = &c.system;
    let it = &c.integrator;
    if let Some((spec, true)) = rc.pairs.iter().find_map(|p| p.physics.sph())
        && s.kt > 0.0
        && spec.density == crate::sph::DensityMode::Continuity
        && (it.kind != IntegratorKind::GwVv || it.lambda != Some(1.0))
    {
        log::warn!(
            "{f}: continuity density with a half-step (λ < 1) velocity went unstable after ≈ 5000 steps at Δt = 0.01 in the measured 3-D SDPD fluid; LAMMPS fix sph (and cases/sdpd-equilibrium.toml) use gw-vv with lambda = 1"
        );
    }
    if let Some((spec, _)) = rc.pairs.iter().find_map(|p| p.physics.sph())
        && spec.density == crate::sph::DensityMode::Continuity
    {
        let vol: f64 = s.box_.iter().product();
        let mass_density = c.particles[0].mass * rc.particle_count() as f64 / vol;
        if (mass_density / spec.rho0 - 1.0).abs() > 1e-3 {
            log::warn!(
                "{f}: continuity density starts every particle at rho0 = {} but the particles fill the box at a mass density of {mass_density:.6}; set pair.0.rho0 or the particles' mass",
                spec.rho0
            );
        }
    }
    Ok(())
}

/// `integrator.dt` against the case's own time scale: refused below
/// [`DT_FLOOR`] × the crossing time, warned when one step at the fastest
/// speed crosses the cutoff (the run would stop as unstable at once) or
/// when γ Δt / m ≥ 1 for a DPD thermostat under an explicit-friction
/// scheme (the explicit friction update overshoots).
fn check_dt_scale(rc: &ResolvedCase) -> Result<()> {
    let dt = rc.case.integrator.dt;
    let f = rc.file.as_str();
    let Some(tau) = crossing_time(rc) else { return Ok(()) };
    if dt < DT_FLOOR * tau {
        return Err(Error::input(
            f,
            "integrator.dt",
            format!(
                "{dt} is below {DT_FLOOR:e} of the time a particle needs to cross the cutoff ({tau:.4e}): nothing would move; \
                 choose dt of order 1e-3 to 1e-2 of that time"
            ),
        ));
    }
    // SPH/SDPD have their own, stricter limits (`check_time_step`).
    let sph = rc.pairs.iter().any(|p| p.physics.sph().is_some());
    if dt > tau && !sph {
        log::warn!(
            "{f}: integrator.dt = {dt} lets the fastest particles cross the cutoff in one step (crossing time {tau:.4e}); \
             the run will most likely stop as unstable within its first steps"
        );
    }
    let m = rc.case.particles.iter().map(|p| p.mass).fold(f64::INFINITY, f64::min);
    for (n, p) in rc.pairs.iter().enumerate() {
        // The splitting schemes' pair maps are stable for any γΔt.
        if let Some(g) = p.physics.thermostat_gamma()
            && g * dt / m >= 1.0
            && !rc.case.integrator.integrator().sweeps_pairs()
        {
            log::warn!(
                "{f}: pair.{n}: gamma dt / m = {:.3} ≥ 1: the explicit friction overshoots (measured by `fluctus sweep \
                 --stability` on the standard fluid: vv blew up from gamma dt = 1.8–2.25, gw-vv with lambda = 0.65 \
                 from 1.1–1.8); keep it well below 1, or use a splitting scheme (integrator.kind = \"shardlow\", \"pair-ou\", \
                 \"strang\" or \"baoab\"), stable at any gamma dt",
                g * dt / m
            );
        }
        // The conservative force's limit, the same for every scheme.
        if let crate::case::PairPhysics::Dpd(x) = &p.physics
            && x.a.abs() * dt * dt / m > A_DT2_HELD * (1.0 + 1e-9)
        {
            log::warn!(
                "{f}: pair.{n}: a dt² / m = {:.3} is beyond {A_DT2_HELD}, the largest step every integrator held in the \
                 measured stability map (a = 25 at dt = 0.08, a = 100 at dt = 0.04; kT there off by 3–12 % at gamma = 4.5); \
                 at 0.64 vv and gw-vv always blew up and the splitting schemes sometimes, and all by 2.56",
                x.a.abs() * dt * dt / m
            );
        }
    }
    Ok(())
}

/// `[[observe]]`: one of each kind, sampling that fits the production run.
fn validate_observe(rc: &ResolvedCase) -> Result<()> {
    let f = rc.file.as_str();
    let c = &rc.case;
    let dt = c.integrator.dt;
    let production = c.integrator.steps.saturating_sub(c.integrator.equilibration);
    for (n, o) in c.observe.iter().enumerate() {
        let k = |x: &str| format!("observe.{n}.{x}");
        let err = |key: &str, m: String| Err(Error::input(f, k(key), m));
        if c.observe[..n].iter().any(|q| q.kind() == o.kind()) {
            return err("kind", format!("`{}` is requested twice; one entry per kind", o.kind()));
        }
        let every = o.every();
        if every == 0 {
            return err("every", "must be ≥ 1 (steps between samples)".into());
        }
        let segments = o.segments();
        if segments == 0 {
            return err("segments", "must be ≥ 1".into());
        }
        if production < every * segments {
            return err(
                "kind",
                format!(
                    "the production run (integrator.steps − equilibration = {production} steps) is shorter than {segments} segment(s) of one sample every {every} steps"
                ),
            );
        }
        if let Some(w) = o.window() {
            let seg_time = (production / segments) as f64 * dt;
            if !(w.is_finite() && w > 0.0) {
                return err("window", format!("must be > 0 (time units; got {w})"));
            }
            if w < 2.0 * every as f64 * dt {
                return err(
                    "window",
                    format!("must span at least two samples ({} time units)", 2.0 * every as f64 * dt),
                );
            }
            if w > 0.5 * seg_time {
                return err(
                    "window",
                    format!(
                        "is {w}, more than half a segment: a segment is (steps − equilibration) / segments × dt = {production} / {segments} × {dt} = {seg_time}, so at most {}; lengthen the run, use fewer segments or a shorter window",
                        0.5 * seg_time
                    ),
                );
            }
        }
        o.check_kind(rc, n)?;
    }
    Ok(())
}
