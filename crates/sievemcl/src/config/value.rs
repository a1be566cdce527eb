//! Parameter values as read from a file or a keyword argument, and their typed conversions.

use std::fmt;

use super::key::Key;
use crate::error::{Error, Result};

/// A parameter value as read from a parameter file or a keyword argument.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigValue {
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A floating-point number.
    Float(f64),
    /// A string.
    Str(String),
    /// A list of numbers (a pose, a set of coefficients).
    Floats(Vec<f64>),
    /// No value: what an optional parameter is by default.
    Null,
}

impl fmt::Display for ConfigValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ConfigValue::Bool(b) => write!(f, "{b}"),
            ConfigValue::Int(i) => write!(f, "{i}"),
            ConfigValue::Float(x) => write!(f, "{x}"),
            ConfigValue::Str(s) => write!(f, "{s:?}"),
            ConfigValue::Floats(v) => {
                let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
                write!(f, "[{}]", items.join(", "))
            }
            ConfigValue::Null => f.write_str("none"),
        }
    }
}

macro_rules! from_into {
    ($($t:ty => $v:ident as $c:ty),* $(,)?) => {
        $(impl From<$t> for ConfigValue {
            fn from(v: $t) -> Self {
                ConfigValue::$v(v as $c)
            }
        })*
    };
}
from_into!(i64 => Int as i64, i32 => Int as i64, u32 => Int as i64, f64 => Float as f64,
           f32 => Float as f64);

impl From<bool> for ConfigValue {
    fn from(v: bool) -> Self {
        ConfigValue::Bool(v)
    }
}
impl From<usize> for ConfigValue {
    /// Saturates at `i64::MAX` (no parameter is that large; validation rejects it).
    fn from(v: usize) -> Self {
        ConfigValue::Int(i64::try_from(v).unwrap_or(i64::MAX))
    }
}
impl From<u64> for ConfigValue {
    /// Saturates at `i64::MAX`.
    fn from(v: u64) -> Self {
        ConfigValue::Int(i64::try_from(v).unwrap_or(i64::MAX))
    }
}
impl From<&str> for ConfigValue {
    fn from(v: &str) -> Self {
        ConfigValue::Str(v.to_string())
    }
}
impl From<String> for ConfigValue {
    fn from(v: String) -> Self {
        ConfigValue::Str(v)
    }
}

/// A Rust type that a parameter can have: converted from a [`ConfigValue`] with the checks of
/// its [`Key`] (type, range, choices), and back.
pub trait ConfigType: Sized + Clone {
    /// Converts `v` for `key`, checking the type and the key's range or choices; the error names
    /// the key and quotes the value.
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self>;
    /// The value as a [`ConfigValue`] (what `Config::get` returns).
    fn to_value(&self) -> ConfigValue;
    /// Checks an already typed value against the key's range or choices.
    fn check(&self, key: &Key) -> Result<()> {
        Self::from_value(key, &self.to_value()).map(|_| ())
    }
}

/// The `type` word of a value for messages.
fn kind(v: &ConfigValue) -> &'static str {
    match v {
        ConfigValue::Bool(_) => "a boolean",
        ConfigValue::Int(_) => "an integer",
        ConfigValue::Float(_) => "a number",
        ConfigValue::Str(_) => "a string",
        ConfigValue::Floats(_) => "a list of numbers",
        ConfigValue::Null => "no value",
    }
}

impl ConfigType for f64 {
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        let x = match v {
            ConfigValue::Float(x) => *x,
            ConfigValue::Int(i) => *i as f64,
            // PyYAML reads `5e-2` (no dot) as a string, map_server and ROS read it as a number.
            ConfigValue::Str(s) => s
                .trim()
                .parse::<f64>()
                .map_err(|_| Error::config(key.name, format!("expected a number, got {v}")))?,
            other => {
                return Err(Error::config(
                    key.name,
                    format!("expected a number, got {} {other}", kind(other)),
                ))
            }
        };
        key.check_number(x)?;
        Ok(x)
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Float(*self)
    }
}

/// An integer parameter: accepts integers, integral floats (`500.0`, `1e3`) and numeric strings.
fn integer(key: &Key, v: &ConfigValue) -> Result<i128> {
    let bad = || Error::config(key.name, format!("expected an integer, got {} {v}", kind(v)));
    let from_f64 = |x: f64| {
        if x.is_finite() && x.fract() == 0.0 && x.abs() < 9.0e18 {
            Ok(x as i128)
        } else {
            Err(bad())
        }
    };
    match v {
        ConfigValue::Int(i) => Ok(*i as i128),
        ConfigValue::Float(x) => from_f64(*x),
        // i128: an integer past the 64-bit range (the bindings pass Python's as decimal text)
        // gets the key's range error, not "expected an integer".
        ConfigValue::Str(s) => match s.trim().parse::<i128>() {
            Ok(i) => Ok(i),
            Err(_) => s.trim().parse::<f64>().map_err(|_| bad()).and_then(from_f64),
        },
        ConfigValue::Bool(_) | ConfigValue::Floats(_) | ConfigValue::Null => Err(bad()),
    }
}

impl ConfigType for usize {
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        let i = integer(key, v)?;
        key.check_number(i as f64)?;
        usize::try_from(i).map_err(|_| {
            Error::config(key.name, format!("expected a non-negative integer, got {v}"))
        })
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::from(*self)
    }
}

impl ConfigType for u64 {
    /// Seeds: any integer; negative values wrap to their two's-complement bits (a seed of −1
    /// is `u64::MAX`), as they did when seeds were read from ROS integers.
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        let i = integer(key, v)?;
        if i < i64::MIN as i128 || i > u64::MAX as i128 {
            return Err(Error::config(key.name, format!("out of the 64-bit range, got {v}")));
        }
        Ok(if i < 0 { i as i64 as u64 } else { i as u64 })
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Int(*self as i64)
    }
}

impl ConfigType for bool {
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        match v {
            ConfigValue::Bool(b) => Ok(*b),
            ConfigValue::Str(s) if s.eq_ignore_ascii_case("true") => Ok(true),
            ConfigValue::Str(s) if s.eq_ignore_ascii_case("false") => Ok(false),
            other => Err(Error::config(key.name, format!("expected true or false, got {other}"))),
        }
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Bool(*self)
    }
}

impl ConfigType for String {
    /// A name; the key's choices (if any) are checked, and an alias of a choice is accepted as
    /// given (the consumer resolves it).
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        match v {
            ConfigValue::Str(s) => {
                key.check_choice(s)?;
                Ok(s.clone())
            }
            other => Err(Error::config(
                key.name,
                format!("expected a name, got {} {other}", kind(other)),
            )),
        }
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Str(self.clone())
    }
}

impl<const N: usize> ConfigType for [f64; N] {
    /// `N` numbers, each checked against the key's range.
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        match v {
            ConfigValue::Floats(xs) if xs.len() == N => {
                let mut out = [0.0; N];
                for (o, &x) in out.iter_mut().zip(xs) {
                    key.check_number(x)?;
                    *o = x;
                }
                Ok(out)
            }
            other => Err(Error::config_value(
                key.name,
                format!("expected a list of {N} numbers, got {} {other}", kind(other)),
                other.to_string(),
            )),
        }
    }
    fn to_value(&self) -> ConfigValue {
        ConfigValue::Floats(self.to_vec())
    }
}

impl<T: ConfigType> ConfigType for Option<T> {
    /// No value ([`ConfigValue::Null`]) or a value of `T`.
    fn from_value(key: &Key, v: &ConfigValue) -> Result<Self> {
        match v {
            ConfigValue::Null => Ok(None),
            v => T::from_value(key, v).map(Some),
        }
    }
    fn to_value(&self) -> ConfigValue {
        self.as_ref().map_or(ConfigValue::Null, T::to_value)
    }
}

/// An enumeration whose variants are parameter values with names (canonical name first, then
/// accepted aliases). Implement it and [`ConfigType`] comes with [`impl_config_enum!`].
pub trait NamedEnum: Sized + Copy + PartialEq + 'static {
    /// Every variant with its names, canonical first.
    const VARIANTS: &'static [(Self, &'static [&'static str])];

    /// The canonical name.
    fn name(self) -> &'static str {
        Self::VARIANTS.iter().find(|(v, _)| *v == self).map_or("?", |(_, names)| names[0])
    }

    /// The variant with this name or alias.
    fn from_name(name: &str) -> Option<Self> {
        Self::VARIANTS.iter().find(|(_, names)| names.contains(&name)).map(|(v, _)| *v)
    }

    /// Canonical names, for messages and docs.
    fn names() -> Vec<&'static str> {
        Self::VARIANTS.iter().map(|(_, n)| n[0]).collect()
    }

    /// The variant named `s`, or an [`Error::Config`] on `key` listing the names.
    fn parse(key: &str, s: &str) -> Result<Self> {
        Self::from_name(s).ok_or_else(|| {
            let names: Vec<String> = Self::names().iter().map(|n| format!("'{n}'")).collect();
            Error::config(key, format!("expected one of {}, got {s:?}", names.join(", ")))
        })
    }

    /// Every variant's `(canonical name, aliases)`: what [`Key::choices`] takes.
    fn choices() -> Vec<(&'static str, &'static [&'static str])> {
        Self::VARIANTS.iter().map(|(_, n)| (n[0], &n[1..])).collect()
    }
}

/// Implements [`ConfigType`] for a [`NamedEnum`].
#[macro_export]
macro_rules! impl_config_enum {
    ($t:ty) => {
        impl $crate::config::ConfigType for $t {
            fn from_value(
                key: &$crate::config::Key,
                v: &$crate::config::ConfigValue,
            ) -> $crate::Result<Self> {
                use $crate::config::NamedEnum;
                match v {
                    $crate::config::ConfigValue::Str(s) => <$t>::from_name(s).ok_or_else(|| {
                        $crate::Error::config(
                            key.name,
                            format!(
                                "unknown value {v}; expected one of {}",
                                <$t>::names().join(", ")
                            ),
                        )
                    }),
                    other => Err($crate::Error::config(
                        key.name,
                        format!(
                            "expected one of {}, got {other}",
                            <$t as NamedEnum>::names().join(", ")
                        ),
                    )),
                }
            }
            fn to_value(&self) -> $crate::config::ConfigValue {
                use $crate::config::NamedEnum;
                $crate::config::ConfigValue::Str(self.name().to_string())
            }
        }
    };
}
