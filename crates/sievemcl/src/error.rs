//! The one error type of the crate.
//!
//! Every fallible constructor validates its input up front, so hot loops are infallible. Variants
//! carry the offending field and value so that callers (the Python bindings, the CLI) can report
//! the file and field to the user.

/// Errors raised by sievemcl.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// An occupancy grid (or its metadata) is invalid.
    #[error("invalid map field `{field}`: {reason}")]
    Map {
        /// The offending field (`resolution`, `data`, `origin`, ...).
        field: String,
        /// What is wrong with it, including the offending value.
        reason: String,
    },
    /// A configuration value is invalid.
    #[error("invalid configuration `{key}`: {reason}")]
    Config {
        /// The parameter name (nav2_amcl spelling where one exists, else as given).
        key: String,
        /// What is wrong with it, including the offending value.
        reason: String,
        /// The offending value as given, where one value is to blame.
        value: Option<String>,
    },
    /// A laser scan is invalid.
    #[error("invalid scan field `{field}`: {reason}")]
    Scan {
        /// The offending field (`ranges`, `angle_increment`, ...).
        field: String,
        /// What is wrong with it, including the offending value.
        reason: String,
    },
    /// A simulator world description is invalid.
    #[error("invalid world{}: field `{field}`: {reason}", world_object(*object, *kind))]
    World {
        /// Index of the offending object in the world's object list, if any.
        object: Option<usize>,
        /// The object's type (`circle`, `wall`, …), when known.
        kind: Option<&'static str>,
        /// The offending field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A precomputed table would exceed its memory budget; refused before allocating.
    #[error("{method} table needs {needed_bytes} bytes, over the budget of {budget_bytes} bytes")]
    TableTooLarge {
        /// The ray casting method that needs the table.
        method: String,
        /// Bytes the table would take.
        needed_bytes: u64,
        /// The configured budget in bytes.
        budget_bytes: u64,
    },
    /// An argument of a function call is invalid (wrong length, out of range, not finite).
    #[error("invalid argument `{name}`: {reason}")]
    InvalidArgument {
        /// The argument name.
        name: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl Error {
    /// Shorthand for [`Error::Map`].
    pub fn map(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Map { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for [`Error::Config`].
    pub fn config(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Config { key: key.into(), reason: reason.into(), value: None }
    }
    /// [`Error::Config`] on `key`, given without a value (`None`, YAML null, `key:` alone).
    pub fn no_value(key: &str) -> Self {
        let what = format!("no value given (None, YAML null or `{key}:` with nothing after it)");
        Error::config(key, what)
    }
    /// [`Error::Config`] on `key`, given a value of a type no key takes (`type_name`, as the
    /// caller's language names it).
    pub fn unsupported_value(key: &str, type_name: &str) -> Self {
        Error::config(key, format!("unsupported value of type {type_name}"))
    }
    /// [`Error::Config`] blaming one value.
    pub fn config_value(
        key: impl Into<String>,
        reason: impl Into<String>,
        value: impl Into<String>,
    ) -> Self {
        Error::Config { key: key.into(), reason: reason.into(), value: Some(value.into()) }
    }
    /// A configuration error raised under the canonical key `canonical`, reported under the
    /// spelling `given` the user wrote (with the canonical name in the reason when they differ).
    pub fn spelled(self, given: &str, canonical: &str) -> Self {
        match self {
            Error::Config { reason, value, .. } if given != canonical => Error::Config {
                key: given.to_string(),
                reason: format!("{reason} (nav2 `{canonical}`)"),
                value,
            },
            Error::Config { reason, value, .. } => {
                Error::Config { key: given.to_string(), reason, value }
            }
            other => other,
        }
    }

    /// The same error with the configuration key renamed (an error raised under the canonical
    /// name, reported under the spelling the user wrote).
    pub fn with_key(self, key: &str) -> Self {
        match self {
            Error::Config { reason, value, .. } => {
                Error::Config { key: key.to_string(), reason, value }
            }
            other => other,
        }
    }
    /// The same error with ` in {source}` (a file) after a configuration error's reason, when a
    /// source is given.
    pub fn in_source(self, source: Option<&str>) -> Self {
        match (self, source) {
            (Error::Config { key, reason, value }, Some(s)) => {
                Error::Config { key, reason: format!("{reason} in {s}"), value }
            }
            (other, _) => other,
        }
    }
    /// A configuration error raised under a canonical key, reported under the spelling the user
    /// gave for it in `given` (`(as given, canonical)` pairs), if any ([`Error::spelled`]).
    pub fn respelled(self, given: &[(String, &str)]) -> Self {
        let found = match &self {
            Error::Config { key, .. } => given.iter().find(|(_, c)| c == key),
            _ => None,
        };
        match found {
            Some((g, c)) => self.clone().spelled(g, c),
            None => self,
        }
    }

    /// [`Error::World`] on `field` of object `object` (of no known type), or of the world.
    pub fn world(
        object: Option<usize>,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Error::World { object, kind: None, field: field.into(), reason: reason.into() }
    }

    /// Shorthand for [`Error::Scan`].
    pub fn scan(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Scan { field: field.into(), reason: reason.into() }
    }
    /// Shorthand for [`Error::InvalidArgument`].
    pub fn arg(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidArgument { name: name.into(), reason: reason.into() }
    }
}

/// ` object 3 (circle)`, ` object 3` or nothing: where in a world an error is.
fn world_object(object: Option<usize>, kind: Option<&str>) -> String {
    match (object, kind) {
        (Some(i), Some(k)) => format!(" object {i} ({k})"),
        (Some(i), None) => format!(" object {i}"),
        (None, _) => String::new(),
    }
}

/// Result alias of the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
