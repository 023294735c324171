//! Body forces: accelerations applied to chosen species (`[[acceleration]]`),
//! added to the pair forces of every force evaluation as f_i += m_i a(x_i).
//! Absent from the step unless a case names one.
//!
//! * constant: a = g everywhere (gravity, a pressure gradient driving a
//!   periodic or wall-bounded flow);
//! * reverse Poiseuille (Backer, Lowe, Hoefsloot & Iedema, J. Chem. Phys.
//!   122, 154503 (2005)): a = +g ê_flow where the coordinate along `across`
//!   is below half the box, −g above it. In each half of width h = L/2 the
//!   steady flow is u(ζ) = ±(ρg / 2η) ζ (h − ζ), ζ the distance from the
//!   half's edge, so the profile measures η with no stress and no walls
//!   (docs/physics.md §8; [`crate::observe`], `profile`).
//!
//! The forcing is not a pair force: it adds nothing to the virial or the
//! pressure, and no potential energy. With an acceleration the total
//! momentum is not conserved (the reverse-Poiseuille forcing cancels only on
//! average), so the kinetic temperature counts D N degrees of freedom; it
//! includes the flow's kinetic energy (a flow U adds ≈ m⟨u²⟩/D to kT).

use crate::geom::Vector;
use serde::{Deserialize, Serialize};

/// One acceleration field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Forcing {
    Constant { g: [f64; 3] },
    ReversePoiseuille { g: f64, flow: usize, across: usize },
}

/// The accelerations of a run, each with the species it acts on.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct External {
    /// (forcing, one flag per species).
    pub fields: Vec<(Forcing, Vec<bool>)>,
}

impl External {
    pub fn is_empty(&self) -> bool {
        self.fields.is_empty()
    }

    /// Adds m_i a(x_i) to `f` for each particle of an accelerated species
    /// (storage order; `half` the box's half edges).
    pub fn add<const D: usize>(
        &self,
        x: &[Vector<D>],
        species: &[u16],
        mass: &[f64],
        half: &Vector<D>,
        f: &mut [Vector<D>],
    ) {
        use rayon::prelude::*;
        for (forcing, on) in &self.fields {
            f.par_iter_mut().enumerate().with_min_len(4096).for_each(|(i, fi)| {
                if !on[species[i] as usize] {
                    return;
                }
                match *forcing {
                    Forcing::Constant { g } => {
                        for k in 0..D {
                            fi[k] += mass[i] * g[k];
                        }
                    }
                    Forcing::ReversePoiseuille { g, flow, across } => {
                        let s = if x[i][across] < half[across] { g } else { -g };
                        fi[flow] += mass[i] * s;
                    }
                }
            });
        }
    }
}
