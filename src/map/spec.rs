//! Spec files (TOML): the fixed parameters of a single-grain setup and swept parameter axes.
//! Unknown keys are rejected by name; values are checked by the same rules as the CLI flags.
use crate::error::{check_range, Error, Result};
use crate::units::{DriveInput, Profile, Setup, KEY_NAMES};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Read and parse a TOML spec; errors are one line naming the file, the line and the key.
pub fn read_spec<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path.display(), e))?;
    toml::from_str(&text).map_err(|e| {
        let line = e.span().map(|s| text[..s.start.min(text.len())].lines().count().max(1));
        let msg = e.message().replace('\n', " ");
        match line {
            Some(l) => Error::invalid(&format!("{}:{l}", path.display()), msg),
            None => Error::invalid(&path.display().to_string(), msg),
        }
    })
}

/// Deserialize an optional fixed-size array, refusing a list of another length (serde alone
/// accepts extra values silently). Use with `#[serde(default, deserialize_with = "exact")]`.
pub fn exact<'de, D, T, const N: usize>(d: D) -> std::result::Result<Option<[T; N]>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    use serde::de::Error as _;
    let Some(v) = Option::<Vec<T>>::deserialize(d)? else { return Ok(None) };
    let n = v.len();
    v.try_into().map(Some).map_err(|_| D::Error::custom(format!("expected a list of {N} values, got {n}")))
}

/// As [`exact`], for an optional list of fixed-size arrays (e.g. RGB colours).
pub fn exact_list<'de, D, T, const N: usize>(d: D) -> std::result::Result<Option<Vec<[T; N]>>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    use serde::de::Error as _;
    let Some(v) = Option::<Vec<Vec<T>>>::deserialize(d)? else { return Ok(None) };
    v.into_iter()
        .map(|x| {
            let n = x.len();
            x.try_into().map_err(|_| D::Error::custom(format!("expected lists of {N} values, got one of {n}")))
        })
        .collect::<std::result::Result<Vec<_>, _>>()
        .map(Some)
}

/// The dotted key of the first difference between two specs (`None` when equal), for "the spec
/// changed" messages; `old` and `new` are any serialisable form of them (TOML or JSON).
pub fn changed_key(old: &serde_json::Value, new: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    fn walk(a: &Value, b: &Value, path: &str) -> Option<String> {
        let sub = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
        match (a, b) {
            (Value::Object(x), Value::Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                keys.into_iter().find_map(|k| match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => walk(u, v, &sub(k)),
                    _ => Some(sub(k)),
                })
            }
            (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
                x.iter().zip(y).enumerate().find_map(|(i, (u, v))| walk(u, v, &format!("{path}[{i}]")))
            }
            _ if a == b => None,
            _ => Some(if path.is_empty() { "(the whole spec)".to_string() } else { path.to_string() }),
        }
    }
    walk(old, new, "")
}

/// A parameter that can be fixed or swept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "lowercase")]
pub enum Param {
    Amp,
    Omega,
    Gamma,
    Zeta,
    Beta,
    Height,
    Rn,
}

impl Param {
    pub fn key(self) -> &'static str {
        match self {
            Param::Amp => "amp",
            Param::Omega => "omega",
            Param::Gamma => "gamma",
            Param::Zeta => "zeta",
            Param::Beta => "beta",
            Param::Height => "height",
            Param::Rn => "rn",
        }
    }
    /// Axis label with units, for figures.
    pub fn label(self) -> &'static str {
        match self {
            Param::Amp => "A (σ)",
            Param::Omega => "ω (√(g/σ))",
            Param::Gamma => "Γ = Aω²/g",
            Param::Zeta => "ζ = Aω/√(gσ)",
            Param::Beta => "β",
            Param::Height => "h (σ)",
            Param::Rn => "r_n",
        }
    }
}

/// The parameters of a single-grain setup as written in a spec (any two of amp, omega, gamma,
/// zeta). Missing rn/height/gravity take the CLI defaults 0.8, 1.82, 1.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fixed {
    pub profile: Option<Profile>,
    pub amp: Option<f64>,
    pub omega: Option<f64>,
    pub gamma: Option<f64>,
    pub zeta: Option<f64>,
    pub beta: Option<f64>,
    pub rn: Option<f64>,
    pub height: Option<f64>,
    pub gravity: Option<f64>,
    pub v0_wall: Option<f64>,
}

impl Fixed {
    /// The same with `p` set to `v`.
    pub fn with(&self, p: Param, v: f64) -> Fixed {
        let mut f = self.clone();
        let slot = match p {
            Param::Amp => &mut f.amp,
            Param::Omega => &mut f.omega,
            Param::Gamma => &mut f.gamma,
            Param::Zeta => &mut f.zeta,
            Param::Beta => &mut f.beta,
            Param::Height => &mut f.height,
            Param::Rn => &mut f.rn,
        };
        *slot = Some(v);
        f
    }

    pub fn get(&self, p: Param) -> Option<f64> {
        match p {
            Param::Amp => self.amp,
            Param::Omega => self.omega,
            Param::Gamma => self.gamma,
            Param::Zeta => self.zeta,
            Param::Beta => self.beta,
            Param::Height => self.height,
            Param::Rn => self.rn,
        }
    }

    /// The validated setup (errors name the spec key).
    pub fn setup(&self) -> Result<Setup> {
        let profile = self.profile.ok_or_else(|| Error::invalid("profile", "missing: sine, parabolic or sawtooth"))?;
        let drive = DriveInput { amp: self.amp, omega: self.omega, gamma: self.gamma, zeta: self.zeta };
        Setup::new(
            profile,
            drive,
            self.beta,
            self.v0_wall,
            self.height.unwrap_or(1.82),
            self.gravity.unwrap_or(1.0),
            self.rn.unwrap_or(0.8),
            &KEY_NAMES,
        )
    }
}

/// A swept axis: `n` values of `param` at the centres of `n` equal cells spanning [min, max].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    pub param: Param,
    pub min: f64,
    pub max: f64,
    pub n: usize,
}

impl AxisSpec {
    /// Check the axis itself (`name` is its key in the spec, e.g. "x").
    pub fn check(&self, name: &str) -> Result<()> {
        check_range(&format!("{name}.min"), self.min, f64::NEG_INFINITY, true, f64::INFINITY, true)?;
        check_range(&format!("{name}.max"), self.max, self.min, true, f64::INFINITY, true)?;
        if self.n == 0 || self.n > 20_000 {
            return Err(Error::range(&format!("{name}.n"), self.n, "[1, 20000]"));
        }
        Ok(())
    }
    /// Value at cell i (its centre).
    pub fn value(&self, i: usize) -> f64 {
        self.min + (i as f64 + 0.5) * (self.max - self.min) / self.n as f64
    }
}

/// Validate a sweep before any work: every corner cell of the swept box must give a valid setup
/// (each parameter's domain is an interval, so the corners bound all points). The error names
/// the axis whose end leaves the domain.
pub fn check_corners(fixed: &Fixed, axes: &[(&str, AxisSpec)]) -> Result<()> {
    for (name, a) in axes {
        a.check(name)?;
        if fixed.get(a.param).is_some() {
            return Err(Error::invalid(a.param.key(), format!("is swept by {name} and also fixed")));
        }
    }
    let k = axes.len();
    for mask in 0..(1usize << k) {
        let mut f = fixed.clone();
        for (j, (_, a)) in axes.iter().enumerate() {
            let v = if mask >> j & 1 == 1 { a.value(a.n - 1) } else { a.value(0) };
            f = f.with(a.param, v);
        }
        f.setup().map_err(|e| {
            let names: Vec<String> = axes.iter().map(|(n, a)| format!("{n} ({})", a.param.key())).collect();
            Error::invalid(&names.join(", "), format!("a corner of the swept range is outside the model's domain: {e}"))
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::changed_key;
    use serde_json::json;

    #[test]
    fn the_first_changed_key_is_named() {
        let a = json!({"x": {"min": 0.0, "n": 4}, "ics": 4, "values": [1, 2]});
        assert_eq!(changed_key(&a, &a), None);
        assert_eq!(
            changed_key(&a, &json!({"x": {"min": 0.0, "n": 5}, "ics": 4, "values": [1, 2]})).as_deref(),
            Some("x.n")
        );
        assert_eq!(
            changed_key(&a, &json!({"x": {"min": 0.0, "n": 4}, "ics": 4, "values": [1, 3]})).as_deref(),
            Some("values[1]")
        );
        assert_eq!(changed_key(&a, &json!({"x": {"min": 0.0, "n": 4}, "values": [1, 2]})).as_deref(), Some("ics"));
    }
}
