//! Case parameters: the `--set key=value` pairs, checked against the keys a case declares.

use anyhow::{anyhow, bail, Context, Result};
use std::collections::BTreeMap;

/// One parameter a case declares: its key, its default (as the user would type it) and what it is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamSpec {
    /// The key of `--set key=value`.
    pub name: &'static str,
    /// The default value, as text.
    pub default: &'static str,
    /// One line on what it is.
    pub help: &'static str,
}

/// The parameter values of one run: every declared key, given or default.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    case: &'static str,
    values: BTreeMap<&'static str, String>,
}

/// Splits `key=value` strings into pairs; the error names the malformed item.
pub fn parse_pairs(items: &[String]) -> Result<Vec<(String, String)>> {
    items
        .iter()
        .map(|it| {
            let (k, v) = it
                .split_once('=')
                .ok_or_else(|| anyhow!("'{it}' is not key=value"))?;
            Ok((k.trim().to_string(), v.trim().to_string()))
        })
        .collect()
}

impl Params {
    /// The values of `specs` with the `given` pairs applied; an unknown key is an error that
    /// names the known keys.
    pub fn new(
        case: &'static str,
        specs: &'static [ParamSpec],
        given: &[(String, String)],
    ) -> Result<Self> {
        let mut values: BTreeMap<&'static str, String> = specs
            .iter()
            .map(|s| (s.name, s.default.to_string()))
            .collect();
        for (k, v) in given {
            let Some(spec) = specs.iter().find(|s| s.name == k) else {
                let known: Vec<_> = specs.iter().map(|s| s.name).collect();
                bail!(
                    "case '{case}' has no parameter '{k}' (known: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                );
            };
            values.insert(spec.name, v.clone());
        }
        Ok(Self { case, values })
    }

    /// The text value of a declared key.
    pub fn text(&self, name: &str) -> Result<&str> {
        self.values
            .get(name)
            .map(String::as_str)
            .ok_or_else(|| anyhow!("case '{}' declares no parameter '{name}'", self.case))
    }

    /// A declared key parsed as a finite number.
    pub fn f64(&self, name: &str) -> Result<f64> {
        let s = self.text(name)?;
        let v: f64 = s
            .parse()
            .with_context(|| format!("case '{}': --set {name}={s} is not a number", self.case))?;
        if !v.is_finite() {
            bail!("case '{}': --set {name}={s} is not finite", self.case);
        }
        Ok(v)
    }

    /// A declared key parsed as a number in `[lo, hi]`; the error names the range.
    pub fn f64_in(&self, name: &str, lo: f64, hi: f64) -> Result<f64> {
        let v = self.f64(name)?;
        if !(lo..=hi).contains(&v) {
            bail!(
                "case '{}': --set {name}={v} is outside [{lo}, {hi}]",
                self.case
            );
        }
        Ok(v)
    }

    /// Every value, numbers as JSON numbers and the rest as strings, for the run summary.
    pub fn to_json(&self) -> BTreeMap<String, serde_json::Value> {
        self.values
            .iter()
            .map(|(k, v)| {
                let j = v
                    .parse::<f64>()
                    .ok()
                    .and_then(serde_json::Number::from_f64)
                    .map_or_else(
                        || serde_json::Value::String(v.clone()),
                        serde_json::Value::Number,
                    );
                (k.to_string(), j)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPECS: &[ParamSpec] = &[
        ParamSpec {
            name: "re",
            default: "100",
            help: "Reynolds number",
        },
        ParamSpec {
            name: "perturb",
            default: "0",
            help: "jitter",
        },
    ];

    #[test]
    fn defaults_given_and_unknown() {
        let p = Params::new("tg", SPECS, &[("re".into(), "400".into())]).unwrap();
        assert_eq!(p.f64("re").unwrap(), 400.0);
        assert_eq!(p.f64("perturb").unwrap(), 0.0);
        let e = Params::new("tg", SPECS, &[("ree".into(), "1".into())])
            .unwrap_err()
            .to_string();
        assert!(e.contains("'ree'") && e.contains("re, perturb"), "{e}");
        let p = Params::new("tg", SPECS, &[("re".into(), "abc".into())]).unwrap();
        assert!(p.f64("re").unwrap_err().to_string().contains("re=abc"));
        assert!(p.f64_in("perturb", 0.1, 1.0).is_err());
        assert_eq!(p.to_json()["re"], serde_json::Value::String("abc".into()));
        assert!(parse_pairs(&["a=1".into(), "b".into()])
            .unwrap_err()
            .to_string()
            .contains("'b'"));
    }
}
