//! Method options (`--opt key=value`): each option is declared once, as an [`OptionSpec`]
//! (name, type with its allowed range or values, default, one-line help); [`OptionMap`] takes
//! the values through the declarations, so that parsing, range checks, error messages and
//! listings (`bench-suite list --variant v`) all come from the same place.
//!
//! ```
//! use sph_core::options::{OptionMap, OptionSpec, Range};
//! const HDX: OptionSpec = OptionSpec::real("hdx", Range::open(0.5, 4.0), 1.5, "h / dx");
//! const SHIFTING: OptionSpec = OptionSpec::flag("shifting", false, "particle shifting");
//! let mut o = OptionMap::parse(&["shifting=on".into()]).unwrap();
//! assert_eq!(o.real(&HDX).unwrap(), 1.5);
//! assert!(o.flag(&SHIFTING).unwrap());
//! o.finish().unwrap();
//! ```

use crate::solver::SolverError;
use std::collections::BTreeMap;
use std::fmt;

/// An enum whose values are chosen by name on the command line. The names, the values and
/// their help come from one table; `Display` and `FromStr` follow from it with
/// [`choice_str!`](crate::choice_str).
pub trait Choice: Copy + PartialEq + Sized + 'static {
    /// Every accepted name with its value and a one-line help. A value may have several names
    /// (aliases); the first one is its printed name.
    const VALUES: &'static [(&'static str, Self, &'static str)];

    /// The printed name of a value.
    fn name(self) -> &'static str {
        Self::VALUES
            .iter()
            .find(|(_, v, _)| *v == self)
            .map(|(n, _, _)| *n)
            .expect("every value of a Choice is in its VALUES table")
    }

    /// The value of a name; the error lists the accepted names.
    fn from_name(s: &str) -> Result<Self, String> {
        Self::VALUES
            .iter()
            .find(|(n, _, _)| *n == s)
            .map(|(_, v, _)| *v)
            .ok_or_else(|| format!("unknown value '{s}' (allowed: {})", Self::allowed()))
    }

    /// The accepted names, comma-separated.
    fn allowed() -> String {
        Self::VALUES
            .iter()
            .map(|(n, _, _)| *n)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Implements `Display` and `FromStr` (error: `String`) of a [`Choice`] from its table.
#[macro_export]
macro_rules! choice_str {
    ($t:ty) => {
        impl ::std::fmt::Display for $t {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str($crate::options::Choice::name(*self))
            }
        }
        impl ::std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                <$t as $crate::options::Choice>::from_name(s)
            }
        }
    };
}

/// One end of a real range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// No limit on this side.
    Unbounded,
    /// The end value is allowed.
    Inclusive(f64),
    /// The end value is not allowed.
    Exclusive(f64),
}

/// The allowed values of a real option. NaN is never allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Lower end.
    pub lo: Bound,
    /// Upper end.
    pub hi: Bound,
}

impl Range {
    /// Any real but NaN.
    pub const ANY: Range = Range {
        lo: Bound::Unbounded,
        hi: Bound::Unbounded,
    };
    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Self {
        Self {
            lo: Bound::Exclusive(lo),
            hi: Bound::Exclusive(hi),
        }
    }
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Self {
        Self {
            lo: Bound::Inclusive(lo),
            hi: Bound::Inclusive(hi),
        }
    }
    /// `(lo, hi]`.
    pub const fn open_closed(lo: f64, hi: f64) -> Self {
        Self {
            lo: Bound::Exclusive(lo),
            hi: Bound::Inclusive(hi),
        }
    }
    /// `[lo, hi)`.
    pub const fn closed_open(lo: f64, hi: f64) -> Self {
        Self {
            lo: Bound::Inclusive(lo),
            hi: Bound::Exclusive(hi),
        }
    }
    /// `>= lo`.
    pub const fn at_least(lo: f64) -> Self {
        Self {
            lo: Bound::Inclusive(lo),
            hi: Bound::Unbounded,
        }
    }
    /// `> lo`.
    pub const fn above(lo: f64) -> Self {
        Self {
            lo: Bound::Exclusive(lo),
            hi: Bound::Unbounded,
        }
    }
    /// Whether `v` lies in the range (false for NaN).
    pub fn contains(&self, v: f64) -> bool {
        let lo_ok = match self.lo {
            Bound::Unbounded => !v.is_nan(),
            Bound::Inclusive(a) => v >= a,
            Bound::Exclusive(a) => v > a,
        };
        let hi_ok = match self.hi {
            Bound::Unbounded => !v.is_nan(),
            Bound::Inclusive(b) => v <= b,
            Bound::Exclusive(b) => v < b,
        };
        lo_ok && hi_ok
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.lo, self.hi) {
            (Bound::Unbounded, Bound::Unbounded) => f.write_str("any"),
            (Bound::Inclusive(a), Bound::Unbounded) => write!(f, ">= {a}"),
            (Bound::Exclusive(a), Bound::Unbounded) => write!(f, "> {a}"),
            (Bound::Unbounded, Bound::Inclusive(b)) => write!(f, "<= {b}"),
            (Bound::Unbounded, Bound::Exclusive(b)) => write!(f, "< {b}"),
            (lo, hi) => {
                match lo {
                    Bound::Inclusive(a) => write!(f, "[{a}, ")?,
                    _ => write!(f, "({}, ", bound_value(lo))?,
                }
                match hi {
                    Bound::Inclusive(b) => write!(f, "{b}]"),
                    _ => write!(f, "{})", bound_value(hi)),
                }
            }
        }
    }
}

fn bound_value(b: Bound) -> f64 {
    match b {
        Bound::Inclusive(v) | Bound::Exclusive(v) => v,
        Bound::Unbounded => f64::NAN,
    }
}

/// The names and help of a [`Choice`], with its type erased (for declarations and listings).
#[derive(Clone, Copy)]
pub struct ChoiceNames(fn() -> Vec<(&'static str, &'static str)>);

impl ChoiceNames {
    /// The table of `T`.
    pub const fn of<T: Choice>() -> Self {
        Self(names_of::<T>)
    }
    /// `(name, help)` of every accepted name.
    pub fn entries(&self) -> Vec<(&'static str, &'static str)> {
        (self.0)()
    }
    /// The accepted names, comma-separated.
    pub fn allowed(&self) -> String {
        let names: Vec<_> = self.entries().into_iter().map(|(n, _)| n).collect();
        names.join(", ")
    }
}

fn names_of<T: Choice>() -> Vec<(&'static str, &'static str)> {
    T::VALUES.iter().map(|(n, _, h)| (*n, *h)).collect()
}

impl fmt::Debug for ChoiceNames {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ChoiceNames({})", self.allowed())
    }
}

/// The type of an option, with what it allows.
#[derive(Clone, Copy, Debug)]
pub enum OptionKind {
    /// on/off (also yes/no, true/false).
    Bool,
    /// A real number in a range.
    Real(Range),
    /// An integer in `[min, max]`.
    Int {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// One of the names of a [`Choice`].
    Choice(ChoiceNames),
}

impl OptionKind {
    /// What the option accepts, for listings and errors: `on|off`, `real in (0.5, 4)`,
    /// `integer >= 1`, `cg|bicgstab|...`.
    pub fn allowed(&self) -> String {
        match self {
            OptionKind::Bool => "on|off".into(),
            OptionKind::Real(r) if *r == Range::ANY => "real".into(),
            OptionKind::Real(r) => match r.lo {
                Bound::Unbounded => format!("real {r}"),
                _ if r.hi == Bound::Unbounded => format!("real {r}"),
                _ => format!("real in {r}"),
            },
            OptionKind::Int { min, max } if *max == i64::MAX => format!("integer >= {min}"),
            OptionKind::Int { min, max } => format!("integer in [{min}, {max}]"),
            OptionKind::Choice(c) => c
                .entries()
                .iter()
                .map(|e| e.0)
                .collect::<Vec<_>>()
                .join("|"),
        }
    }
}

/// The default of an option.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OptionDefault {
    /// A fixed bool.
    Bool(bool),
    /// A fixed real.
    Real(f64),
    /// A fixed integer.
    Int(i64),
    /// A fixed choice, by name.
    Choice(&'static str),
    /// Depends on the scene, as described; the method supplies the value at take time.
    Scene(&'static str),
}

impl fmt::Display for OptionDefault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OptionDefault::Bool(b) => f.write_str(if *b { "on" } else { "off" }),
            OptionDefault::Real(v) => write!(f, "{v}"),
            OptionDefault::Int(v) => write!(f, "{v}"),
            OptionDefault::Choice(s) | OptionDefault::Scene(s) => f.write_str(s),
        }
    }
}

/// The declaration of one method option.
#[derive(Clone, Copy, Debug)]
pub struct OptionSpec {
    /// The `--opt` key.
    pub name: &'static str,
    /// Type and allowed values.
    pub kind: OptionKind,
    /// Default.
    pub default: OptionDefault,
    /// One line on what it does.
    pub help: &'static str,
}

impl OptionSpec {
    /// An on/off option.
    pub const fn flag(name: &'static str, default: bool, help: &'static str) -> Self {
        Self {
            name,
            kind: OptionKind::Bool,
            default: OptionDefault::Bool(default),
            help,
        }
    }
    /// A real option in `range`.
    pub const fn real(name: &'static str, range: Range, default: f64, help: &'static str) -> Self {
        Self {
            name,
            kind: OptionKind::Real(range),
            default: OptionDefault::Real(default),
            help,
        }
    }
    /// An integer option in `[min, max]`.
    pub const fn int(
        name: &'static str,
        min: i64,
        max: i64,
        default: i64,
        help: &'static str,
    ) -> Self {
        Self {
            name,
            kind: OptionKind::Int { min, max },
            default: OptionDefault::Int(default),
            help,
        }
    }
    /// A choice among the names of `T`, with the default given by name.
    pub const fn choice<T: Choice>(
        name: &'static str,
        default: &'static str,
        help: &'static str,
    ) -> Self {
        Self {
            name,
            kind: OptionKind::Choice(ChoiceNames::of::<T>()),
            default: OptionDefault::Choice(default),
            help,
        }
    }
    /// A real option in `range` whose default depends on the scene, described by `text`
    /// (e.g. `"0 when the scene is viscous, else 0.02"`); the method supplies the value with
    /// [`OptionMap::real_or`].
    pub const fn real_from_scene(
        name: &'static str,
        range: Range,
        text: &'static str,
        help: &'static str,
    ) -> Self {
        Self {
            name,
            kind: OptionKind::Real(range),
            default: OptionDefault::Scene(text),
            help,
        }
    }
    /// A choice among the names of `T` whose default depends on the scene, described by
    /// `text`; the method supplies the value with [`OptionMap::choice_or`].
    pub const fn choice_from_scene<T: Choice>(
        name: &'static str,
        text: &'static str,
        help: &'static str,
    ) -> Self {
        Self {
            name,
            kind: OptionKind::Choice(ChoiceNames::of::<T>()),
            default: OptionDefault::Scene(text),
            help,
        }
    }

    /// Parses and checks a value against this declaration; the error names the option, the
    /// value and what is allowed.
    pub fn parse(&self, s: &str) -> Result<Value, SolverError> {
        let bad = |why: &str| {
            SolverError::Option(format!(
                "{}={s}: {why}; allowed: {}",
                self.name,
                self.kind.allowed()
            ))
        };
        match self.kind {
            OptionKind::Bool => match s {
                "on" | "yes" | "true" => Ok(Value::Bool(true)),
                "off" | "no" | "false" => Ok(Value::Bool(false)),
                _ => Err(bad("not on/off (also yes/no, true/false)")),
            },
            OptionKind::Real(range) => {
                let v: f64 = s.parse().map_err(|_| bad("not a number"))?;
                if range.contains(v) {
                    Ok(Value::Real(v))
                } else {
                    Err(bad("out of range"))
                }
            }
            OptionKind::Int { min, max } => {
                let v: i64 = s.parse().map_err(|_| bad("not an integer"))?;
                if (min..=max).contains(&v) {
                    Ok(Value::Int(v))
                } else {
                    Err(bad("out of range"))
                }
            }
            OptionKind::Choice(names) => names
                .entries()
                .iter()
                .find(|(n, _)| *n == s)
                .map(|(n, _)| Value::Choice(n))
                .ok_or_else(|| bad("unknown value")),
        }
    }

    /// The fixed default as a value (`None` when it depends on the scene). Panics when the
    /// declaration is inconsistent (a default of another type or outside its range), which
    /// [`check_declarations`] finds in a test.
    pub fn fixed_default(&self) -> Option<Value> {
        let text = match self.default {
            OptionDefault::Scene(_) => return None,
            OptionDefault::Bool(b) => return Some(Value::Bool(b)).filter(|_| self.is_bool()),
            OptionDefault::Real(v) => v.to_string(),
            OptionDefault::Int(v) => v.to_string(),
            OptionDefault::Choice(s) => s.to_string(),
        };
        let v = self.parse(&text).ok()?;
        let same_type = matches!(
            (self.default, v),
            (OptionDefault::Real(_), Value::Real(_))
                | (OptionDefault::Int(_), Value::Int(_))
                | (OptionDefault::Choice(_), Value::Choice(_))
        );
        same_type.then_some(v)
    }

    fn is_bool(&self) -> bool {
        matches!(self.kind, OptionKind::Bool)
    }
}

/// Checks a list of declarations: unique names, each fixed default of its option's type and
/// in its range. The error names the first bad declaration.
pub fn check_declarations(specs: &[OptionSpec]) -> Result<(), String> {
    for (i, s) in specs.iter().enumerate() {
        if specs[..i].iter().any(|t| t.name == s.name) {
            return Err(format!("option '{}' declared twice", s.name));
        }
        if !matches!(s.default, OptionDefault::Scene(_)) && s.fixed_default().is_none() {
            return Err(format!(
                "option '{}': default {} is not {}",
                s.name,
                s.default,
                s.kind.allowed()
            ));
        }
    }
    Ok(())
}

/// Checks that a method's parse took every option it declares, and nothing else: the keys
/// recorded in `taken` (an [`OptionMap`] after the method read it) against `specs`. The
/// error lists both sets.
pub fn check_all_taken(specs: &[OptionSpec], taken: &OptionMap) -> Result<(), String> {
    let used: Vec<&str> = taken.used().keys().map(String::as_str).collect();
    let mut declared: Vec<&str> = specs.iter().map(|s| s.name).collect();
    declared.sort_unstable();
    if used != declared {
        return Err(format!("taken {used:?}, declared {declared:?}"));
    }
    Ok(())
}

/// The option table of a method: one line per option with its name, type and range,
/// default and help.
pub fn options_table(specs: &[OptionSpec]) -> String {
    use std::fmt::Write as _;
    let rows: Vec<[String; 4]> = specs
        .iter()
        .map(|s| {
            [
                s.name.to_string(),
                s.kind.allowed(),
                s.default.to_string(),
                s.help.to_string(),
            ]
        })
        .collect();
    let head = ["option", "type", "default", "help"].map(String::from);
    let width = |c: usize| {
        rows.iter()
            .chain(std::iter::once(&head))
            .map(|r| r[c].chars().count())
            .max()
            .unwrap_or(0)
    };
    let (w0, w1, w2) = (width(0), width(1), width(2));
    let mut out = String::new();
    for r in std::iter::once(&head).chain(&rows) {
        let _ = writeln!(
            out,
            "  {:<w0$}  {:<w1$}  {:<w2$}  {}",
            r[0], r[1], r[2], r[3]
        );
    }
    out
}

/// A parsed option value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// on/off.
    Bool(bool),
    /// A real.
    Real(f64),
    /// An integer.
    Int(i64),
    /// A choice, by its name as given.
    Choice(&'static str),
}

/// `--opt key=value` pairs; a method takes the keys it declares and [`finish`](Self::finish)
/// rejects the rest, so that a misspelt option is an error, not silently ignored.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OptionMap {
    given: BTreeMap<String, String>,
    used: BTreeMap<String, String>,
}

impl OptionMap {
    /// From `key=value` pairs.
    pub fn new<I: IntoIterator<Item = (String, String)>>(pairs: I) -> Self {
        Self {
            given: pairs.into_iter().collect(),
            used: BTreeMap::new(),
        }
    }
    /// Parses `key=value` strings.
    pub fn parse(items: &[String]) -> Result<Self, SolverError> {
        let mut pairs = Vec::new();
        for it in items {
            let (k, v) = it
                .split_once('=')
                .ok_or_else(|| SolverError::Option(format!("'{it}' is not key=value")))?;
            pairs.push((k.trim().to_string(), v.trim().to_string()));
        }
        Ok(Self::new(pairs))
    }
    /// Whether the user gave `key`.
    pub fn has(&self, key: &str) -> bool {
        self.given.contains_key(key)
    }
    /// Sets a default for `key` when the user did not give one (per-case defaults).
    pub fn default_for(&mut self, key: &str, value: &str) {
        self.given
            .entry(key.to_string())
            .or_insert_with(|| value.to_string());
    }

    /// Takes the option of `spec`: the given value parsed and checked by the declaration, or
    /// the default (`scene_default` for an option whose default depends on the scene, which
    /// must then be given, and only then). Records the value used.
    fn take_value(
        &mut self,
        spec: &OptionSpec,
        scene_default: Option<Value>,
    ) -> Result<Value, SolverError> {
        let v = match self.given.remove(spec.name) {
            Some(s) => spec.parse(&s)?,
            None => {
                match (spec.default, scene_default) {
                    (OptionDefault::Scene(_), Some(v)) => v,
                    (OptionDefault::Scene(_), None) => {
                        panic!("option '{}': its default depends on the scene; take it with a *_or method", spec.name)
                    }
                    (_, None) => spec.fixed_default().unwrap_or_else(|| {
                        panic!(
                            "option '{}': bad declared default {}",
                            spec.name, spec.default
                        )
                    }),
                    (_, Some(_)) => {
                        panic!("option '{}': declared with a fixed default, taken with a scene default", spec.name)
                    }
                }
            }
        };
        let shown = match v {
            Value::Bool(b) => b.to_string(),
            Value::Real(x) => x.to_string(),
            Value::Int(i) => i.to_string(),
            Value::Choice(s) => s.to_string(),
        };
        self.used.insert(spec.name.to_string(), shown);
        Ok(v)
    }

    /// An on/off option with a fixed default.
    pub fn flag(&mut self, spec: &OptionSpec) -> Result<bool, SolverError> {
        self.take_flag(spec, None)
    }
    /// A real option with a fixed default.
    pub fn real(&mut self, spec: &OptionSpec) -> Result<f64, SolverError> {
        self.take_real(spec, None)
    }
    /// A real option whose default depends on the scene: `scene_default` (declared with
    /// [`OptionSpec::real_from_scene`]).
    pub fn real_or(&mut self, spec: &OptionSpec, scene_default: f64) -> Result<f64, SolverError> {
        self.take_real(spec, Some(Value::Real(scene_default)))
    }
    /// An integer option with a fixed default.
    pub fn int(&mut self, spec: &OptionSpec) -> Result<i64, SolverError> {
        match self.take_value(spec, None)? {
            Value::Int(i) => Ok(i),
            other => panic!("option '{}' is not an integer ({other:?})", spec.name),
        }
    }
    /// A choice option with a fixed default.
    pub fn choice<T: Choice>(&mut self, spec: &OptionSpec) -> Result<T, SolverError> {
        self.take_choice(spec, None)
    }
    /// A choice option whose default depends on the scene: `scene_default`.
    pub fn choice_or<T: Choice>(
        &mut self,
        spec: &OptionSpec,
        scene_default: T,
    ) -> Result<T, SolverError> {
        self.take_choice(spec, Some(Value::Choice(scene_default.name())))
    }

    fn take_flag(&mut self, spec: &OptionSpec, d: Option<Value>) -> Result<bool, SolverError> {
        match self.take_value(spec, d)? {
            Value::Bool(b) => Ok(b),
            other => panic!("option '{}' is not on/off ({other:?})", spec.name),
        }
    }
    fn take_real(&mut self, spec: &OptionSpec, d: Option<Value>) -> Result<f64, SolverError> {
        match self.take_value(spec, d)? {
            Value::Real(x) => Ok(x),
            other => panic!("option '{}' is not a real ({other:?})", spec.name),
        }
    }
    fn take_choice<T: Choice>(
        &mut self,
        spec: &OptionSpec,
        d: Option<Value>,
    ) -> Result<T, SolverError> {
        match self.take_value(spec, d)? {
            Value::Choice(name) => {
                let v = T::from_name(name).unwrap_or_else(|e| {
                    panic!(
                        "option '{}' is declared with another choice table: {e}",
                        spec.name
                    )
                });
                // An alias is recorded by the value's printed name.
                self.used
                    .insert(spec.name.to_string(), v.name().to_string());
                Ok(v)
            }
            other => panic!("option '{}' is not a choice ({other:?})", spec.name),
        }
    }

    /// Errors on any key not taken.
    pub fn finish(&self) -> Result<(), SolverError> {
        if let Some((k, v)) = self.given.iter().next() {
            return Err(SolverError::Option(format!(
                "unknown option '{k}={v}' (known: {})",
                self.used.keys().cloned().collect::<Vec<_>>().join(", ")
            )));
        }
        Ok(())
    }
    /// The options in effect (given or default), for the run summary.
    pub fn used(&self) -> &BTreeMap<String, String> {
        &self.used
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Colour {
        Red,
        Blue,
    }
    impl Choice for Colour {
        const VALUES: &'static [(&'static str, Self, &'static str)] = &[
            ("red", Colour::Red, "the red one"),
            ("blue", Colour::Blue, "the blue one"),
            ("azure", Colour::Blue, "same as blue"),
        ];
    }
    crate::choice_str!(Colour);

    const ALPHA: OptionSpec = OptionSpec::real_from_scene(
        "alpha",
        Range::at_least(0.0),
        "0 when viscous, else 0.02",
        "viscosity",
    );
    const DELTA: OptionSpec = OptionSpec::real("delta", Range::at_least(0.0), 0.1, "delta-SPH");
    const HDX: OptionSpec = OptionSpec::real("hdx", Range::open(0.5, 4.0), 1.5, "h over dx");
    const SHIFTING: OptionSpec = OptionSpec::flag("shifting", false, "shifting");
    const STEPS: OptionSpec = OptionSpec::int("steps", 1, i64::MAX, 50, "steps");
    const COLOUR: OptionSpec = OptionSpec::choice::<Colour>("colour", "red", "which colour");
    const ALL: &[OptionSpec] = &[ALPHA, DELTA, HDX, SHIFTING, STEPS, COLOUR];

    #[test]
    fn options_take_defaults_and_reject_unknown() {
        let mut o = OptionMap::parse(&["alpha=0.05".into(), "shifting=on".into()]).unwrap();
        assert_eq!(o.real_or(&ALPHA, 0.02).unwrap(), 0.05);
        assert!(o.flag(&SHIFTING).unwrap());
        assert_eq!(o.real(&DELTA).unwrap(), 0.1);
        assert_eq!(o.int(&STEPS).unwrap(), 50);
        assert_eq!(o.choice::<Colour>(&COLOUR).unwrap(), Colour::Red);
        o.finish().unwrap();
        assert_eq!(o.used().get("delta").unwrap(), "0.1");
        assert_eq!(o.used().get("shifting").unwrap(), "true");
        let mut o2 = OptionMap::parse(&["kernal=x".into()]).unwrap();
        let _ = o2.real(&HDX);
        assert!(o2.finish().unwrap_err().to_string().contains("kernal"));
        assert!(OptionMap::parse(&["novalue".into()]).is_err());
        let mut o3 = OptionMap::parse(&["alpha=abc".into()]).unwrap();
        assert!(o3.real_or(&ALPHA, 0.1).is_err());
    }

    #[test]
    fn bools_accept_every_spelling_by_the_declared_type() {
        for (s, b) in [
            ("on", true),
            ("yes", true),
            ("true", true),
            ("off", false),
            ("no", false),
            ("false", false),
        ] {
            let mut o = OptionMap::parse(&[format!("shifting={s}")]).unwrap();
            assert_eq!(o.flag(&SHIFTING).unwrap(), b, "{s}");
        }
        // A choice or a real does not take "on".
        let mut o = OptionMap::parse(&["colour=on".into(), "hdx=yes".into()]).unwrap();
        assert!(o.choice::<Colour>(&COLOUR).is_err());
        assert!(o.real(&HDX).is_err());
    }

    #[test]
    fn bad_values_name_the_option_and_what_is_allowed() {
        let err = |item: &str, take: &dyn Fn(&mut OptionMap) -> Result<(), SolverError>| {
            let mut o = OptionMap::parse(&[item.to_string()]).unwrap();
            take(&mut o).unwrap_err().to_string()
        };
        let e = err("hdx=0.1", &|o| o.real(&HDX).map(drop));
        assert!(e.contains("hdx=0.1") && e.contains("(0.5, 4)"), "{e}");
        let e = err("hdx=nan", &|o| o.real(&HDX).map(drop));
        assert!(e.contains("hdx=nan") && e.contains("(0.5, 4)"), "{e}");
        let e = err("delta=-1", &|o| o.real(&DELTA).map(drop));
        assert!(e.contains("delta=-1") && e.contains(">= 0"), "{e}");
        let e = err("colour=green", &|o| o.choice::<Colour>(&COLOUR).map(drop));
        assert!(
            e.contains("colour=green") && e.contains("red|blue|azure"),
            "{e}"
        );
        let e = err("shifting=maybe", &|o| o.flag(&SHIFTING).map(drop));
        assert!(e.contains("shifting=maybe") && e.contains("on|off"), "{e}");
        let e = err("steps=0", &|o| o.int(&STEPS).map(drop));
        assert!(e.contains("steps=0") && e.contains("integer >= 1"), "{e}");
        let e = err("steps=2.5", &|o| o.int(&STEPS).map(drop));
        assert!(e.contains("not an integer"), "{e}");
    }

    #[test]
    fn choices_come_from_one_table() {
        assert_eq!(Colour::Blue.to_string(), "blue");
        assert_eq!("azure".parse::<Colour>(), Ok(Colour::Blue));
        let mut o = OptionMap::parse(&["colour=azure".into()]).unwrap();
        assert_eq!(o.choice::<Colour>(&COLOUR).unwrap(), Colour::Blue);
        assert_eq!(o.used().get("colour").unwrap(), "blue");
        let e = "green".parse::<Colour>().unwrap_err();
        assert!(e.contains("red, blue, azure"), "{e}");
        // A scene default is recorded by its printed name.
        let mut o = OptionMap::default();
        let c = OptionSpec::choice_from_scene::<Colour>("colour", "blue if wet", "c");
        assert_eq!(o.choice_or(&c, Colour::Blue).unwrap(), Colour::Blue);
        assert_eq!(o.used().get("colour").unwrap(), "blue");
    }

    #[test]
    fn declarations_are_checked_and_listed() {
        check_declarations(ALL).unwrap();
        let dup = [HDX, HDX];
        assert!(check_declarations(&dup).unwrap_err().contains("twice"));
        let bad = [OptionSpec::real("hdx", Range::open(0.5, 4.0), 5.0, "h")];
        assert!(check_declarations(&bad).is_err());
        let bad = [OptionSpec::choice::<Colour>("colour", "green", "c")];
        assert!(check_declarations(&bad).is_err());
        let t = options_table(ALL);
        for s in ALL {
            assert!(t.contains(s.name) && t.contains(s.help), "{t}");
        }
        assert!(t.contains("0 when viscous, else 0.02") && t.contains("real in (0.5, 4)"));
    }
}
