//! Method settings as users give them (CLI flags, Python keyword arguments): which method, its
//! optional knobs, the default free set. One place for the defaults, shared by `sc identify`
//! and `slidercrank.identify`.

use super::fit::Method;
use super::rga::RgaOptions;
use super::rls::RlsOptions;
use super::varpro::VarproOptions;
use super::{FreeSet, IdentifyError};

/// A method by its stable name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MethodName {
    /// `rga`: the RGA over r, l genes (linear parameters by least squares), then a polish.
    Rga,
    /// `rga-paper`: the paper's Sec. 3.1 RGA.
    RgaPaper,
    /// `rls`: recursive least squares, Eqs. 45-47.
    Rls,
    /// `varpro` (the default): separable least squares, a coarse grid then variable
    /// projection.
    Varpro,
}

impl MethodName {
    /// Parse a stable name (`rga`, `rga-paper` or `rga_paper`, `rls`, `varpro`).
    pub fn parse(name: &str) -> Result<MethodName, IdentifyError> {
        match name.trim() {
            "rga" => Ok(MethodName::Rga),
            "rga-paper" | "rga_paper" => Ok(MethodName::RgaPaper),
            "rls" => Ok(MethodName::Rls),
            "varpro" => Ok(MethodName::Varpro),
            other => Err(IdentifyError::Option {
                option: "method",
                reason: format!("unknown method `{other}` (known: rga, rga-paper, rls, varpro)"),
            }),
        }
    }

    /// The stable name.
    pub fn name(self) -> &'static str {
        match self {
            MethodName::Rga => "rga",
            MethodName::RgaPaper => "rga-paper",
            MethodName::Rls => "rls",
            MethodName::Varpro => "varpro",
        }
    }

    fn is_ga(self) -> bool {
        matches!(self, MethodName::Rga | MethodName::RgaPaper)
    }
}

/// Optional knobs; `None` means the method's default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MethodSettings {
    /// GA seed (default 0).
    pub seed: Option<u64>,
    /// GA population (default 40 for rga, 200 for rga-paper).
    pub pop: Option<usize>,
    /// GA generations (default 30 for rga, 100 for rga-paper).
    pub gens: Option<usize>,
    /// GA crossover probability (default 1).
    pub crossover: Option<f64>,
    /// GA mutation probability (default 0.08).
    pub mutation: Option<f64>,
    /// The D of Eq. 37a (default 1).
    pub d: Option<f64>,
    /// varpro grid points per geometry parameter (default 10).
    pub grid: Option<usize>,
    /// RLS initial covariance scale (default 1e8).
    pub p0: Option<f64>,
    /// RLS forgetting factor (default 1).
    pub forgetting: Option<f64>,
}

impl MethodSettings {
    /// Names of the knobs that were given but do not apply to `name`.
    pub fn ignored(&self, name: MethodName) -> Vec<&'static str> {
        let ga = [
            ("seed", self.seed.is_some()),
            ("pop", self.pop.is_some()),
            ("gens", self.gens.is_some()),
            ("crossover", self.crossover.is_some()),
            ("mutation", self.mutation.is_some()),
            ("d", self.d.is_some()),
        ];
        let mut out = Vec::new();
        if !name.is_ga() {
            out.extend(ga.iter().filter(|(_, on)| *on).map(|(n, _)| *n));
        }
        if name != MethodName::Varpro && self.grid.is_some() {
            out.push("grid");
        }
        if name != MethodName::Rls {
            for (n, on) in [
                ("p0", self.p0.is_some()),
                ("forgetting", self.forgetting.is_some()),
            ] {
                if on {
                    out.push(n);
                }
            }
        }
        out
    }

    /// The method with its options, validated.
    pub fn method(&self, name: MethodName) -> Result<Method, IdentifyError> {
        let seed = self.seed.unwrap_or(0);
        let ga = |base: RgaOptions| -> Result<RgaOptions, IdentifyError> {
            let o = RgaOptions {
                population: self.pop.unwrap_or(base.population),
                generations: self.gens.unwrap_or(base.generations),
                crossover: self.crossover.unwrap_or(base.crossover),
                mutation: self.mutation.unwrap_or(base.mutation),
                d: self.d.unwrap_or(base.d),
                seed,
            };
            o.validate()?;
            Ok(o)
        };
        let method = match name {
            MethodName::Rga => {
                let base = match Method::default_rga(seed) {
                    Method::Rga(o) => o,
                    _ => RgaOptions::default(),
                };
                Method::Rga(ga(base)?)
            }
            MethodName::RgaPaper => Method::RgaPaper(ga(RgaOptions::default())?),
            MethodName::Rls => {
                let d = RlsOptions::default();
                let o = RlsOptions {
                    p0: self.p0.unwrap_or(d.p0),
                    forgetting: self.forgetting.unwrap_or(d.forgetting),
                    initial: None,
                };
                o.validate()?;
                Method::Rls(o)
            }
            MethodName::Varpro => {
                let o = VarproOptions {
                    grid: self.grid.unwrap_or(VarproOptions::default().grid),
                    ..VarproOptions::default()
                };
                o.validate()?;
                Method::Varpro(o)
            }
        };
        Ok(method)
    }
}

/// The free set: `names` (default m1, m2, m3, r, l; m1, m2, m3 for RLS, which needs the
/// geometry known), plus c_d with `with_damping`, with the paper's bounds.
pub fn free_set(
    name: MethodName,
    names: Option<&[&str]>,
    with_damping: bool,
) -> Result<FreeSet, IdentifyError> {
    let mut list: Vec<&str> = match names {
        Some(n) => n
            .iter()
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
            .collect(),
        None if name == MethodName::Rls => vec!["m1", "m2", "m3"],
        None => vec!["m1", "m2", "m3", "r", "l"],
    };
    if with_damping {
        list.push("c_d");
    }
    FreeSet::from_names(&list)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_ignored_knobs() {
        let s = MethodSettings {
            pop: Some(60),
            p0: Some(1e6),
            ..MethodSettings::default()
        };
        assert_eq!(s.ignored(MethodName::Rga), vec!["p0"]);
        assert_eq!(s.ignored(MethodName::Rls), vec!["pop"]);
        let Method::Rga(o) = s.method(MethodName::Rga).unwrap() else {
            panic!()
        };
        assert_eq!((o.population, o.generations), (60, 30));
        let Method::RgaPaper(o) = MethodSettings::default()
            .method(MethodName::RgaPaper)
            .unwrap()
        else {
            panic!()
        };
        assert_eq!((o.population, o.generations, o.mutation), (200, 100, 0.08));
        let e = MethodSettings {
            grid: Some(1),
            ..MethodSettings::default()
        }
        .method(MethodName::Varpro)
        .unwrap_err();
        assert!(e.to_string().contains("grid"));
        assert!(MethodName::parse("simplex")
            .unwrap_err()
            .to_string()
            .contains("rga-paper"));
        assert_eq!(free_set(MethodName::Rls, None, true).unwrap().free.len(), 4);
    }
}
