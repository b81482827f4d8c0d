//! Identification of the slider-crank's parameters from traces (the paper's Secs. 3-4 and
//! beyond): the equation error of Eq. 36-37, least squares on the regressor (Eqs. 42-43, 51),
//! RLS (Eqs. 45-47), separable least squares, the paper's RGA and an RGA that reaches the
//! global optimum reliably, a Levenberg-Marquardt polish, and the uncertainty at the optimum.
//!
//! Parameters are addressed by [`Param`] in the fixed order m1, m2, m3, r, l, c_d. Those not
//! free keep the values of the template [`Params`] (the known motor, load and fixed values).

pub mod data;
pub mod expansion;
pub mod fit;
pub mod identifiability;
pub mod job;
pub mod lsq;
pub mod polish;
pub mod refine;
pub mod replica;
pub mod report;
pub mod rga;
pub mod rls;
pub mod rng;
pub mod robust;
pub mod settings;
pub mod shooting;
pub mod slider;
pub mod uncertainty;
pub mod varpro;

use serde::Serialize;

use crate::effects::CrankViscousDamping;
use crate::params::Params;
use crate::regressor::Column;

pub use data::EquationData;
pub use fit::{identify, Fit, History, Method};

/// An identifiable parameter (the paper's m1, m2, m3, r, l and Eq. 49's C_d).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// Disk mass, kg.
    M1,
    /// Rod mass, kg.
    M2,
    /// Slider mass, kg.
    M3,
    /// Crank radius, m.
    R,
    /// Rod length, m.
    L,
    /// Crank viscous damping C_d, N m s/rad (`crank_viscous_damping`).
    Cd,
}

/// All parameters in their fixed order.
pub const ALL: [Param; 6] = [
    Param::M1,
    Param::M2,
    Param::M3,
    Param::R,
    Param::L,
    Param::Cd,
];

impl Param {
    /// Stable name, as in `--free` and the result JSON (`m1`, `m2`, `m3`, `r`, `l`, `c_d`).
    pub fn name(self) -> &'static str {
        match self {
            Param::M1 => "m1",
            Param::M2 => "m2",
            Param::M3 => "m3",
            Param::R => "r",
            Param::L => "l",
            Param::Cd => "c_d",
        }
    }

    /// Parse a stable name.
    pub fn from_name(name: &str) -> Option<Param> {
        ALL.iter().copied().find(|p| p.name() == name.trim())
    }

    /// Index in [`ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// True for the parameters the equation is linear in (masses and C_d).
    pub fn is_linear(self) -> bool {
        !matches!(self, Param::R | Param::L)
    }

    /// The regressor column of a linear parameter.
    pub fn column(self) -> Option<Column> {
        match self {
            Param::M1 => Some(Column::M1),
            Param::M2 => Some(Column::M2),
            Param::M3 => Some(Column::M3),
            Param::Cd => Some(Column::CrankViscousDamping),
            Param::R | Param::L => None,
        }
    }

    /// The feasible domain of the paper's Tables 1 and 2 (C_d: 0-0.001).
    pub fn paper_bounds(self) -> (f64, f64) {
        match self {
            Param::M1 | Param::M2 | Param::M3 | Param::L => (0.0, 1.0),
            Param::R => (0.0, 0.1),
            Param::Cd => (0.0, 1e-3),
        }
    }
}

/// The six values in [`ALL`] order.
pub type Values = [f64; 6];

/// Read the six values from parameters (c_d = 0 when the effect is absent).
pub fn values_of(p: &Params) -> Values {
    let m = &p.mechanism;
    let c_d = p.effects.crank_viscous_damping.map_or(0.0, |e| e.c_d);
    [m.m1, m.m2, m.m3, m.r, m.l, c_d]
}

/// A copy of `template` with the six values written in (c_d creates or updates the
/// `crank_viscous_damping` effect; with `keep_damping` false and c_d = 0 it is removed).
pub fn with_values(template: &Params, v: &Values, keep_damping: bool) -> Params {
    let mut p = template.clone();
    p.mechanism.m1 = v[0];
    p.mechanism.m2 = v[1];
    p.mechanism.m3 = v[2];
    p.mechanism.r = v[3];
    p.mechanism.l = v[4];
    p.effects.crank_viscous_damping = if keep_damping || v[5] != 0.0 {
        Some(CrankViscousDamping { c_d: v[5] })
    } else {
        None
    };
    p
}

/// Which parameters are free, and their bounds (the search domain).
#[derive(Debug, Clone, PartialEq)]
pub struct FreeSet {
    /// Free parameters in [`ALL`] order.
    pub free: Vec<Param>,
    /// Bounds (lower, upper) for each of the six parameters.
    pub bounds: [(f64, f64); 6],
}

impl FreeSet {
    /// The paper's problems: m1, m2, m3, r, l (Table 1), plus C_d with `damping` (Table 2),
    /// with the paper's feasible domains.
    pub fn paper(damping: bool) -> FreeSet {
        let mut free = vec![Param::M1, Param::M2, Param::M3, Param::R, Param::L];
        if damping {
            free.push(Param::Cd);
        }
        FreeSet {
            free,
            bounds: ALL.map(Param::paper_bounds),
        }
    }

    /// A free set from names, with the paper's bounds.
    pub fn from_names(names: &[&str]) -> Result<FreeSet, IdentifyError> {
        let mut free = Vec::new();
        for n in names {
            let p =
                Param::from_name(n).ok_or_else(|| IdentifyError::UnknownParam(n.to_string()))?;
            if !free.contains(&p) {
                free.push(p);
            }
        }
        free.sort();
        if free.is_empty() {
            return Err(IdentifyError::NothingFree);
        }
        Ok(FreeSet {
            free,
            bounds: ALL.map(Param::paper_bounds),
        })
    }

    /// Free linear parameters (masses and C_d), in order.
    pub fn linear(&self) -> Vec<Param> {
        self.free
            .iter()
            .copied()
            .filter(|p| p.is_linear())
            .collect()
    }

    /// Free nonlinear parameters (r, l), in order.
    pub fn nonlinear(&self) -> Vec<Param> {
        self.free
            .iter()
            .copied()
            .filter(|p| !p.is_linear())
            .collect()
    }

    /// Whether `p` is free.
    pub fn is_free(&self, p: Param) -> bool {
        self.free.contains(&p)
    }

    /// Bounds of the local polishes (LM), per free parameter: the linear parameters (masses,
    /// C_d) may leave their search domain (an unconstrained least-squares optimum can) but stay
    /// physical (>= 0); the geometry stays inside its domain.
    pub fn polish_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.free
            .iter()
            .map(|p| {
                if p.is_linear() {
                    (0.0, f64::INFINITY)
                } else {
                    self.bounds[p.index()]
                }
            })
            .unzip()
    }

    /// Check bounds: finite, lower < upper.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        for p in &self.free {
            let (lo, hi) = self.bounds[p.index()];
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(IdentifyError::Bounds {
                    param: p.name(),
                    lo,
                    hi,
                });
            }
        }
        Ok(())
    }
}

/// Errors of identification.
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// A `--free` name is not a parameter.
    #[error("unknown parameter `{0}` (known: m1, m2, m3, r, l, c_d)")]
    UnknownParam(String),
    /// No parameter is free.
    #[error("no parameter is free: name at least one of m1, m2, m3, r, l, c_d")]
    NothingFree,
    /// Bad bounds.
    #[error("bounds of `{param}` must be finite with lower < upper (got {lo}..{hi})")]
    Bounds {
        /// The parameter.
        param: &'static str,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A trace lacks omega or alpha.
    #[error("trace {name}: {channel} is missing (estimate the derivatives first)")]
    MissingChannel {
        /// The trace.
        name: String,
        /// `omega` or `alpha`.
        channel: &'static str,
    },
    /// Too few samples for the number of free parameters.
    #[error("{samples} samples cannot determine {params} parameters")]
    TooFewSamples {
        /// Samples.
        samples: usize,
        /// Free parameters.
        params: usize,
    },
    /// The template parameters are invalid.
    #[error(transparent)]
    Params(#[from] crate::error::ParamError),
    /// A method option is out of range.
    #[error("invalid option `{option}`: {reason}")]
    Option {
        /// The option.
        option: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The method needs a parameter to be free or fixed.
    #[error("{0}")]
    Unsupported(String),
}
