//! Parameters of the AFS recognition network (`../shared/spec/afs.md`: Parameters),
//! checked before any work, and the cell file's `[recognition]` section.

use serde::{Deserialize, Serialize};

/// alpha, l_max, beta, rho and c_max of `../shared/spec/afs.md`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AfsParams {
    /// Shadow intensity next to an obstacle, 0 < alpha < 1.
    pub alpha: f64,
    /// Shadow size (Manhattan distance), 0 ≤ l_max ≤ n + m.
    pub l_max: u32,
    /// Learning rate, 0 < beta < 1.
    pub beta: f64,
    /// Similarity (vigilance) threshold, 0 < rho < 1.
    pub rho: f64,
    /// Cluster centres sought in initiation, ≥ 1.
    pub c_max: u32,
}

/// A parameter out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("AFS parameter {name} = {value}: {expected}")]
pub struct ParamError {
    pub name: &'static str,
    pub value: String,
    pub expected: String,
}

fn open_unit(name: &'static str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(ParamError {
            name,
            value: v.to_string(),
            expected: "must be a number with 0 < value < 1".into(),
        })
    }
}

/// Checks the two parameters the shadow needs (for `afs shadow`).
pub fn validate_shadow(alpha: f64, l_max: u32, n: usize, m: usize) -> Result<(), ParamError> {
    AfsParams {
        alpha,
        l_max,
        ..AfsParams::default()
    }
    .validate(Some((n, m)))
}

impl AfsParams {
    /// Checks every range; `n` × `m` is the map size (for l_max ≤ n + m), when known.
    pub fn validate(&self, size: Option<(usize, usize)>) -> Result<(), ParamError> {
        open_unit("alpha", self.alpha)?;
        open_unit("beta", self.beta)?;
        open_unit("rho", self.rho)?;
        if self.c_max < 1 {
            return Err(ParamError {
                name: "c_max",
                value: self.c_max.to_string(),
                expected: "must be an integer >= 1".into(),
            });
        }
        if let Some((n, m)) = size {
            if self.l_max as usize > n + m {
                return Err(ParamError {
                    name: "l_max",
                    value: self.l_max.to_string(),
                    expected: format!("must be an integer with 0 <= l_max <= n + m = {}", n + m),
                });
            }
        }
        Ok(())
    }
}

/// `[recognition]` of the cell file: the robots' network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecognitionConfig {
    pub alpha: f64,
    pub l_max: u32,
    pub beta: f64,
    pub rho: f64,
    pub c_max: u32,
    /// A trained model (`cellctl afs train --save`) every robot starts from when
    /// it has no network of its own yet; relative to the cell file. It brings its
    /// own parameters. None: robots start empty.
    pub model: Option<String>,
}

impl RecognitionConfig {
    pub fn params(&self) -> AfsParams {
        AfsParams {
            alpha: self.alpha,
            l_max: self.l_max,
            beta: self.beta,
            rho: self.rho,
            c_max: self.c_max,
        }
    }
}

impl Default for RecognitionConfig {
    fn default() -> Self {
        let p = AfsParams::default();
        Self {
            alpha: p.alpha,
            l_max: p.l_max,
            beta: p.beta,
            rho: p.rho,
            c_max: p.c_max,
            model: None,
        }
    }
}

impl Default for AfsParams {
    /// The defaults of the cell, chosen from `cellctl afs eval` (see BENCHMARKS.md).
    fn default() -> Self {
        Self {
            alpha: 0.5,
            l_max: 4,
            beta: 0.2,
            rho: 0.6,
            c_max: 8,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_checked() {
        let ok = AfsParams::default();
        ok.validate(Some((4, 4))).expect("valid");
        for (p, name) in [
            (AfsParams { alpha: 0.0, ..ok }, "alpha"),
            (AfsParams { alpha: 1.0, ..ok }, "alpha"),
            (
                AfsParams {
                    beta: f64::NAN,
                    ..ok
                },
                "beta",
            ),
            (AfsParams { rho: 1.5, ..ok }, "rho"),
            (
                AfsParams {
                    rho: f64::INFINITY,
                    ..ok
                },
                "rho",
            ),
            (AfsParams { c_max: 0, ..ok }, "c_max"),
            (AfsParams { l_max: 9, ..ok }, "l_max"),
        ] {
            assert_eq!(p.validate(Some((4, 4))).expect_err(name).name, name);
        }
        AfsParams { l_max: 8, ..ok }
            .validate(Some((4, 4)))
            .expect("l_max = n + m is allowed");
    }
}
