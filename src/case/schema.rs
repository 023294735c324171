//! The case file's schema: serde structs with an enum for every physics
//! choice, so a misspelled choice is refused when the file is read, naming
//! the key and the allowed values. The key names are a contract (README,
//! "Case files"): new keys may be added, none renamed.

use crate::integrate::Integrator;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    pub system: SystemSpec,
    pub particles: Vec<ParticleSpec>,
    #[serde(default)]
    pub pair: Vec<toml::Table>,
    pub integrator: IntegratorSpec,
    #[serde(default)]
    pub output: OutputSpec,
    #[serde(default)]
    pub neighbour: NeighbourSpec,
    /// The observables to measure (`[[observe]]`); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub observe: Vec<ObserveSpec>,
    /// Rigid bodies of frozen sites (`[[body]]`); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub body: Vec<BodySpec>,
    /// Body forces (`[[acceleration]]`); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub acceleration: Vec<AccelerationSpec>,
    /// The contact repulsion between bodies' surfaces (`[body_contact]`);
    /// none by default ([`crate::body::Contact`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_contact: Option<BodyContactSpec>,
}

/// `[body_contact]`: every two bodies' surfaces (sphere–sphere,
/// sphere–slab) repel by the WCA potential of their gap h,
/// 4ε[(σ/h)¹² − (σ/h)⁶] + ε for h < 2^{1/6} σ ([`crate::body::Contact`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyContactSpec {
    /// Only `"wca"` (the default).
    #[serde(default)]
    pub kind: BodyContactKind,
    /// ε, an energy (compare with system.kT).
    pub epsilon: f64,
    /// σ, a length: the surfaces repel where their gap is below 2^{1/6} σ.
    pub sigma: f64,
}

impl BodyContactSpec {
    /// The repulsion it names.
    pub fn contact(&self) -> crate::body::Contact {
        crate::body::Contact { epsilon: self.epsilon, sigma: self.sigma }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyContactKind {
    #[default]
    Wca,
}

/// One `[[acceleration]]`: a body force m a on the particles of `species`
/// (default: every species that is not the sites of a body).
/// `kind = "constant"`: `g` a vector of D components. `kind =
/// "reverse-poiseuille"`: `g` a number, +g along `flow` where the
/// coordinate `across` is below half the box, −g above
/// ([`crate::body::external`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelerationSpec {
    #[serde(default)]
    pub kind: AccelerationKind,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub species: Vec<String>,
    pub g: Amount,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow: Option<Axis>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub across: Option<Axis>,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AccelerationKind {
    #[default]
    Constant,
    ReversePoiseuille,
}

/// A number or a list of numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Amount {
    Number(f64),
    List(Vec<f64>),
}

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// One `[[body]]` entry: one or more rigid bodies of one shape, their sites
/// the particles of a `[[particles]]` species that is placed only inside
/// them (that entry's `mass`, and its `number_density` (random sites) or
/// `lattice = "sc"` + `spacing` (a lattice centred on each body) as the
/// site density inside the body). Every body of an entry has the same
/// sites (one template). Other species are not placed inside a body
/// (`carve`, default true).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// The species of its sites.
    pub species: String,
    pub shape: BodyShape,
    /// Sphere (disc in 2-D) radius (`shape = "sphere"` only).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub radius: f64,
    /// `shape = "slab"` (a wall): the axis normal to it (default z in 3-D,
    /// y in 2-D) and its full thickness; it spans the box across the other
    /// axes, centred on the axis component of each of `centers`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<Axis>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thickness: Option<f64>,
    /// Centres of the bodies, one per body.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub centers: Vec<Vec<f64>>,
    /// Or: this many bodies at random centres, no two closer than
    /// 2 radius + `gap` (periodic), and none overlapping another entry's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// Smallest surface-to-surface distance of randomly placed bodies (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    #[serde(default)]
    pub motion: BodyMotion,
    /// `motion = "moving"`: the imposed velocity (D components, default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec<f64>>,
    /// `motion = "moving"`: the imposed angular velocity (3 components in
    /// 3-D, 1 (about z) in 2-D; default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angular_velocity: Option<Vec<f64>>,
    /// Remove the other species' particles from inside the bodies at set-up.
    #[serde(default = "yes")]
    pub carve: bool,
    /// Bounce mobile particles back off the body's surface (its sphere)
    /// when they cross it (default true): soft sites at the fluid's density
    /// do not keep the solvent out on their own.
    #[serde(default = "yes")]
    pub bounce_back: bool,
}

fn yes() -> bool {
    true
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyShape {
    /// A sphere (a disc in 2-D) of `radius`.
    Sphere,
    /// A wall: a slab of `thickness` normal to `axis`, spanning the box
    /// across the other axes (held fixed or moving in its plane).
    Slab,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyMotion {
    /// Moves under the forces and torques of the fluid.
    #[default]
    Free,
    /// Held in place; the force and torque on it are recorded (drag).
    Fixed,
    /// At the imposed `velocity` and `angular_velocity`.
    Moving,
}

impl BodySpec {
    /// The number of bodies of this entry.
    pub fn bodies(&self) -> usize {
        if self.centers.is_empty() { self.count.unwrap_or(0) as usize } else { self.centers.len() }
    }
    /// The slab's normal axis (its default in `dim` dimensions).
    pub fn normal(&self, dim: usize) -> usize {
        self.axis.map_or(dim - 1, |a| a.index())
    }
    /// Half the extent of the body along the normal (slab) or its radius.
    pub fn half_width(&self) -> f64 {
        match self.shape {
            BodyShape::Sphere => self.radius,
            BodyShape::Slab => 0.5 * self.thickness.unwrap_or(0.0),
        }
    }
    /// The body's shape contains the point at (minimum-image) offset `d`
    /// from its centre.
    pub fn contains(&self, d: &[f64]) -> bool {
        match self.shape {
            BodyShape::Sphere => d.iter().map(|x| x * x).sum::<f64>() < self.radius * self.radius,
            BodyShape::Slab => d[self.normal(d.len())].abs() < self.half_width(),
        }
    }
    /// The volume of one body in a box of edges `l` (area in 2-D).
    pub fn volume(&self, l: &[f64]) -> f64 {
        let d = l.len();
        match self.shape {
            BodyShape::Sphere if d == 2 => std::f64::consts::PI * self.radius.powi(2),
            BodyShape::Sphere => 4.0 / 3.0 * std::f64::consts::PI * self.radius.powi(3),
            BodyShape::Slab => {
                let n = self.normal(d);
                self.thickness.unwrap_or(0.0)
                    * l.iter().enumerate().filter(|(k, _)| *k != n).map(|(_, x)| x).product::<f64>()
            }
        }
    }
    /// Two bodies (this one at `a`, `other` at `b`, periodic offset
    /// `d = a − b` by the minimum image) are at least `gap` apart.
    pub fn clear_of(&self, other: &BodySpec, d: &[f64], gap: f64) -> bool {
        let dim = d.len();
        match (self.shape, other.shape) {
            (BodyShape::Sphere, BodyShape::Sphere) => {
                d.iter().map(|x| x * x).sum::<f64>() >= (self.radius + other.radius + gap).powi(2)
            }
            (BodyShape::Slab, BodyShape::Slab) if self.normal(dim) != other.normal(dim) => false,
            (BodyShape::Slab, _) => d[self.normal(dim)].abs() >= self.half_width() + other.half_width() + gap,
            (_, BodyShape::Slab) => d[other.normal(dim)].abs() >= self.half_width() + other.half_width() + gap,
        }
    }
    /// The motion, with imposed velocities padded to three components.
    pub fn motion(&self, dim: usize) -> crate::body::Motion {
        use crate::body::Motion;
        match self.motion {
            BodyMotion::Free => Motion::Free,
            BodyMotion::Fixed => Motion::Fixed,
            BodyMotion::Moving => {
                let v = self.velocity.clone().unwrap_or_default();
                let w = self.angular_velocity.clone().unwrap_or_default();
                let velocity = std::array::from_fn(|k| v.get(k).copied().unwrap_or(0.0));
                let angular_velocity = if dim == 2 {
                    [0.0, 0.0, w.first().copied().unwrap_or(0.0)]
                } else {
                    std::array::from_fn(|k| w.get(k).copied().unwrap_or(0.0))
                };
                Motion::Moving { velocity, angular_velocity }
            }
        }
    }
}

/// One `[[observe]]` entry. All sampling runs after `integrator.equilibration`.
/// The correlation observables split the production run into `segments`
/// equal, independent segments (default 8): each gives its own estimate and
/// the errors are the segments' standard error. `window` is the longest lag
/// (time units) and may be at most half a segment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ObserveSpec {
    /// Green–Kubo shear viscosity from the traceless pressure tensor,
    /// sampled every step (the random stress is white: its lag-0 term needs
    /// every step; docs/physics.md, "Observables").
    Viscosity {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
    },
    /// Velocity autocorrelation per species and D from its integral.
    Vacf {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
    },
    /// Mean-squared displacement per species (all time origins) and D from
    /// its slope, fitted from `fit_from` (default window/4) to `window`.
    Msd {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fit_from: Option<f64>,
    },
    /// Radial distribution function of all particles up to `r_max`
    /// (default: half the shortest box edge), `bins` shells (default 100).
    Rdf {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        r_max: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        bins: Option<u64>,
    },
    /// Velocity-component histograms per species and a Kolmogorov–Smirnov
    /// test against Maxwell–Boltzmann at the case's kT.
    VelocityDistribution {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        bins: Option<u64>,
    },
    /// Configurational temperature of the conservative forces (and the
    /// per-component kinetic temperatures).
    ConfigurationalTemperature {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
    },
    /// Number density, mass density and velocity in `bins` slabs along
    /// `axis`, over segments; with a reverse-Poiseuille forcing across the
    /// same axis, or a constant one between walls normal to it, the
    /// viscosity from the flow profile.
    Profile {
        axis: Axis,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        bins: Option<u64>,
        /// Channel flow: the layer next to each wall face left out of the
        /// parabola fit (default: the longest pair cutoff, where the fluid
        /// feels the wall's sites).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wall_layer: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
        /// The species counted (default: every species but bodies' sites).
        #[serde(default, skip_serializing_if = "Vec::is_empty")]
        species: Vec<String>,
    },
    /// The rigid bodies: free bodies' translational and rotational kT, the
    /// force and torque on held and moving ones (drag), with errors.
    Body {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        /// With a window (time units): the free bodies' translational and
        /// rotational VACF and their MSD over `segments` (default 8), and
        /// D, D_r from them.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        window: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
    },
    /// Transverse-current autocorrelation C⊥(k, t) at the box's smallest
    /// wave vectors (n = 1 … `modes` along each axis, default 2) and the
    /// shear viscosity from its decay, extrapolated to k → 0
    /// (`src/observe/transverse_current.rs`).
    TransverseCurrent {
        window: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        every: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segments: Option<u64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        modes: Option<u64>,
    },
}

impl ObserveSpec {
    pub fn kind(&self) -> &'static str {
        match self {
            ObserveSpec::Viscosity { .. } => "viscosity",
            ObserveSpec::Vacf { .. } => "vacf",
            ObserveSpec::TransverseCurrent { .. } => "transverse-current",
            ObserveSpec::Msd { .. } => "msd",
            ObserveSpec::Rdf { .. } => "rdf",
            ObserveSpec::VelocityDistribution { .. } => "velocity-distribution",
            ObserveSpec::ConfigurationalTemperature { .. } => "configurational-temperature",
            ObserveSpec::Body { .. } => "body",
            ObserveSpec::Profile { .. } => "profile",
        }
    }
    /// Sampling interval in steps (its default per kind).
    pub fn every(&self) -> u64 {
        match self {
            ObserveSpec::Viscosity { .. } => 1,
            ObserveSpec::Vacf { every, .. } => every.unwrap_or(1),
            ObserveSpec::TransverseCurrent { every, .. } => every.unwrap_or(10),
            ObserveSpec::Msd { every, .. } => every.unwrap_or(10),
            ObserveSpec::Rdf { every, .. } => every.unwrap_or(100),
            ObserveSpec::VelocityDistribution { every, .. } => every.unwrap_or(100),
            ObserveSpec::ConfigurationalTemperature { every, .. } => every.unwrap_or(10),
            ObserveSpec::Body { every, .. } => every.unwrap_or(1),
            ObserveSpec::Profile { every, .. } => every.unwrap_or(10),
        }
    }
    pub fn segments(&self) -> u64 {
        match self {
            ObserveSpec::Viscosity { segments, .. }
            | ObserveSpec::Vacf { segments, .. }
            | ObserveSpec::TransverseCurrent { segments, .. }
            | ObserveSpec::Msd { segments, .. }
            | ObserveSpec::Profile { segments, .. } => segments.unwrap_or(8),
            ObserveSpec::Body { window: Some(_), segments, .. } => segments.unwrap_or(8),
            ObserveSpec::Rdf { .. }
            | ObserveSpec::VelocityDistribution { .. }
            | ObserveSpec::ConfigurationalTemperature { .. }
            | ObserveSpec::Body { .. } => 1,
        }
    }
    pub fn window(&self) -> Option<f64> {
        match self {
            ObserveSpec::Viscosity { window, .. }
            | ObserveSpec::Vacf { window, .. }
            | ObserveSpec::TransverseCurrent { window, .. }
            | ObserveSpec::Msd { window, .. } => Some(*window),
            ObserveSpec::Body { window, .. } => *window,
            ObserveSpec::Rdf { .. }
            | ObserveSpec::VelocityDistribution { .. }
            | ObserveSpec::ConfigurationalTemperature { .. }
            | ObserveSpec::Profile { .. } => None,
        }
    }
}

impl ObserveSpec {
    /// The checks of its own keys against the case (the sampling that fits
    /// the run is checked for every kind alike, in `validate`).
    pub(crate) fn check_kind(&self, rc: &super::ResolvedCase, n: usize) -> crate::error::Result<()> {
        use crate::error::Error;
        let (f, c) = (rc.file.as_str(), &rc.case);
        let err = |key: &str, m: String| Err(Error::input(f, format!("observe.{n}.{key}"), m));
        match self {
            ObserveSpec::Msd { window, fit_from, .. } => {
                if let Some(a) = fit_from
                    && !(a.is_finite() && *a >= 0.0 && a < window)
                {
                    return err("fit_from", format!("must be ≥ 0 and below the window {window} (got {a})"));
                }
            }
            ObserveSpec::Rdf { r_max, bins, .. } => {
                let half = crate::geom::half_shortest_edge(&c.system.box_);
                if let Some(r) = r_max
                    && !(r.is_finite() && *r > 0.0 && *r <= half)
                {
                    return err(
                        "r_max",
                        format!("must be > 0 and at most half the shortest box edge, {half} (got {r})"),
                    );
                }
                if *bins == Some(0) {
                    return err("bins", "must be ≥ 1".into());
                }
            }
            ObserveSpec::VelocityDistribution { bins, .. } => {
                if *bins == Some(0) {
                    return err("bins", "must be ≥ 1".into());
                }
                if c.system.kt <= 0.0 {
                    return err(
                        "kind",
                        "velocity-distribution tests against Maxwell–Boltzmann at system.kT, which is 0".into(),
                    );
                }
            }
            ObserveSpec::ConfigurationalTemperature { .. } => {
                for (p, pair) in rc.pairs.iter().enumerate() {
                    if let Some((spec, _)) = pair.physics.sph()
                        && spec.density != crate::sph::DensityMode::Summation
                    {
                        return Err(Error::input(
                        f,
                        format!("pair.{p}.density"),
                        "configurational-temperature needs density = \"summation\" (with continuity the density, and so U, is not a function of the positions)".to_string(),
                    ));
                    }
                }
            }
            ObserveSpec::Profile { axis, bins, species, wall_layer, .. } => {
                if axis.index() >= c.system.dimension {
                    return err("axis", format!("{axis:?} is not an axis of a {}-D box", c.system.dimension));
                }
                match *bins {
                    Some(0) => return err("bins", "must be ≥ 1".into()),
                    Some(b) if b > 100_000 => {
                        return err("bins", format!("at most 100000 (got {b}): every bin is kept per segment"));
                    }
                    _ => {}
                }
                if let Some(w) = wall_layer {
                    let l = c.system.box_.get(axis.index()).copied().unwrap_or(0.0);
                    if !(w.is_finite() && *w >= 0.0 && 2.0 * w < l) {
                        return err(
                            "wall_layer",
                            format!("must be ≥ 0 and below half the box edge, {} (got {w})", 0.5 * l),
                        );
                    }
                }
                for sp in species {
                    if rc.species_index(sp).is_none() {
                        return err("species", format!("unknown species `{sp}`"));
                    }
                }
            }
            ObserveSpec::Body { window, segments, .. } => {
                if c.body.is_empty() {
                    return err("kind", "\"body\" observes rigid bodies, and the case has no [[body]]".into());
                }
                if window.is_none() && segments.is_some() {
                    return err(
                        "segments",
                        "only with a window (the bodies' VACF and MSD are what is segmented)".into(),
                    );
                }
            }
            ObserveSpec::TransverseCurrent { modes, segments, .. } => {
                if *segments == Some(1) {
                    return err("segments", "must be ≥ 2 (the errors are the jackknife over segments)".into());
                }
                if let Some(m) = modes
                    && !(1..=16).contains(m)
                {
                    return err("modes", format!("must be 1 … 16 wave numbers per axis (got {m})"));
                }
                if c.system.dimension < 2 {
                    return err("kind", "a transverse current needs at least 2 dimensions".into());
                }
            }
            ObserveSpec::Viscosity { .. } | ObserveSpec::Vacf { .. } => {}
        }
        Ok(())
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    pub dimension: usize,
    #[serde(rename = "box")]
    pub box_: Vec<f64>,
    #[serde(rename = "kT")]
    pub kt: f64,
    pub seed: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    pub species: String,
    #[serde(default = "one")]
    pub mass: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub number_density: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice: Option<Lattice>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing: Option<f64>,
    /// A flow added to the thermal velocities ([`InitialFlow`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_flow: Option<InitialFlow>,
    /// U of `initial_flow`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flow_amplitude: Option<f64>,
    /// A LAMMPS data file (path relative to the case file) whose atoms of
    /// LAMMPS type `type` are this species: positions, image flags,
    /// velocities (when the file has them), and the mass and box when the
    /// case gives none ([`super::from_data`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from: Option<String>,
    /// The LAMMPS atom type of `from` (default 1 when the file has one type).
    #[serde(rename = "type", default, skip_serializing_if = "Option::is_none")]
    pub lammps_type: Option<u32>,
    /// The atom style of `from` when its `Atoms` line has no `# style`
    /// hint: `atomic` (default), `sph` or `meso`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atom_style: Option<String>,
}

fn one() -> f64 {
    1.0
}

/// Lattice sites a species is placed on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Lattice {
    /// Simple cubic (square in 2-D), sites at the cell centres.
    Sc,
}

/// A flow added to the thermal velocities of a species.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InitialFlow {
    /// 2-D, square box: u = U sin(kx) cos(ky), v = −U cos(kx) sin(ky), k = 2π/L.
    TaylorGreen,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum IntegratorKind {
    /// Velocity-Verlet, dissipative force at the half-step velocity (λ = ½).
    #[serde(rename = "vv")]
    Vv,
    /// Groot–Warren modified velocity-Verlet with λ.
    #[serde(rename = "gw-vv")]
    GwVv,
    /// Shardlow S1 splitting (the thermostat pair by pair, then conservative VV).
    #[serde(rename = "shardlow")]
    Shardlow,
    /// O·VV with the exact pair Ornstein–Uhlenbeck sweep.
    #[serde(rename = "pair-ou")]
    PairOu,
    /// O(Δt/2)·VV·O(Δt/2).
    #[serde(rename = "strang")]
    Strang,
    /// B·A·O·A·B.
    #[serde(rename = "baoab")]
    Baoab,
}

impl IntegratorSpec {
    /// The checks of the scheme's own parameters (`file` names the case).
    pub(crate) fn check(&self, file: &str) -> crate::error::Result<()> {
        let err = |k: &str, m: &str| Err(crate::error::Error::input(file, k, m));
        match (self.kind, self.lambda) {
            (IntegratorKind::Vv, None) => Ok(()),
            (IntegratorKind::Vv, Some(_)) => {
                err("integrator.lambda", "only for kind = \"gw-vv\" (\"vv\" is λ = ½ by construction)")
            }
            (IntegratorKind::GwVv, None) => {
                err("integrator.lambda", "required for kind = \"gw-vv\" (Groot–Warren use 0.65)")
            }
            (IntegratorKind::GwVv, Some(l)) if (0.0..=1.0).contains(&l) => Ok(()),
            (IntegratorKind::GwVv, Some(l)) => err("integrator.lambda", &format!("must be in [0, 1] (got {l})")),
            (
                IntegratorKind::Shardlow | IntegratorKind::PairOu | IntegratorKind::Strang | IntegratorKind::Baoab,
                None,
            ) => Ok(()),
            (
                IntegratorKind::Shardlow | IntegratorKind::PairOu | IntegratorKind::Strang | IntegratorKind::Baoab,
                Some(_),
            ) => err("integrator.lambda", "only for kind = \"gw-vv\" (the splitting schemes have no λ)"),
        }
    }
    /// The scheme this spec names.
    pub fn integrator(&self) -> Integrator {
        match self.kind {
            IntegratorKind::Vv => Integrator::Vv,
            IntegratorKind::GwVv => Integrator::GwVv { lambda: self.lambda.unwrap_or(0.5) },
            IntegratorKind::Shardlow => Integrator::Shardlow,
            IntegratorKind::PairOu => Integrator::PairOu,
            IntegratorKind::Strang => Integrator::Strang,
            IntegratorKind::Baoab => Integrator::Baoab,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    pub kind: IntegratorKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    pub dt: f64,
    pub steps: u64,
    #[serde(default)]
    pub equilibration: u64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    #[serde(default = "hundred")]
    pub thermo_every: u64,
    #[serde(default)]
    pub trajectory_every: u64,
    #[serde(default)]
    pub checkpoint_every: u64,
    /// Every this many steps a frame of `trajectory.lammpstrj`, a LAMMPS
    /// text dump (`id type x y z vx vy vz ix iy iz`) for OVITO and
    /// MDAnalysis ([`crate::io::dump`]); 0 (default) writes none.
    #[serde(default, skip_serializing_if = "is_zero_u64")]
    pub dump_every: u64,
}

fn is_zero_u64(v: &u64) -> bool {
    *v == 0
}

fn hundred() -> u64 {
    100
}

impl Default for OutputSpec {
    fn default() -> Self {
        OutputSpec { thermo_every: 100, trajectory_every: 0, checkpoint_every: 0, dump_every: 0 }
    }
}

/// Neighbour-list settings (an extension of the core contract).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeighbourSpec {
    /// Verlet skin beyond the largest cutoff. The default 0 rebuilds the list
    /// in every force sweep: for DPD fluids (thermal speeds ≈ 1, Δt ≈ 0.01–0.04,
    /// r_c = 1) some particle crosses half of any affordable skin within a
    /// step or two, and the sweep costs less than a list 2–3 times longer
    /// (measured, N = 24 000, 2 threads: skin 0 / 0.1 / 0.2 / 0.3 give 3.73 /
    /// 3.23 / 2.76 / 2.45 M particle-steps/s at Δt = 0.04 and 3.71 / 3.40 /
    /// 3.67 / 3.76 M at Δt = 0.01). Slow, dense or long-ranged physics wants
    /// a skin: SPH/SDPD pairs default to 0.2 h (see [`super::PairPhysics::default_skin`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin: Option<f64>,
}
