//! Sections of the configuration: typed parameter structs that own their keys.

use super::row::KeyInfo;
use super::store::{values_of, Values};
use super::value::ConfigValue;
use crate::error::Result;

/// A typed parameter struct whose fields are configuration keys: it lists its keys (with
/// defaults and valid values), builds itself from the [`Values`] of a [`Config`] (unset keys take the section's
/// defaults) and validates itself. Declared with `params!`, which writes all of this from one
/// table of fields.
///
/// [`Config`]: crate::filter::Config
pub trait Section: Sized + Clone + Default {
    /// The section's name (the struct's).
    const NAME: &'static str;
    /// The keys this section owns, in declaration order.
    fn keys() -> &'static [KeyInfo];
    /// The section as configured: the values set in `values`, the section's defaults for the
    /// rest, validated.
    fn from_values(values: &Values) -> Result<Self>;
    /// Every key with its value, in declaration order.
    fn values(&self) -> Vec<(&'static str, ConfigValue)>;
    /// Checks every field's range and the section's cross-field constraints.
    fn validate(&self) -> Result<()>;
}

/// A section type's table, as a [`KeysFn`] (`keys_of::<BeamModelParams>`).
pub fn keys_of<S: Section>() -> &'static [KeyInfo] {
    S::keys()
}

/// Joins doc-comment lines into one paragraph.
pub fn join_doc(lines: &[&str]) -> String {
    lines.iter().map(|l| l.trim()).filter(|l| !l.is_empty()).collect::<Vec<_>>().join(" ")
}

/// A section from `(key, value)` pairs (any spelling of its keys; unset keys take its defaults),
/// validated; errors name a key as it was given. `of` says what an unknown key is not a
/// parameter of ([`values_of`]).
pub fn section_from_pairs<S, I, K>(pairs: I, of: &str) -> Result<S>
where
    S: Section,
    I: IntoIterator<Item = (K, ConfigValue)>,
    K: AsRef<str>,
{
    let rows: Vec<&'static KeyInfo> = S::keys().iter().collect();
    let (values, given) = values_of(&rows, pairs, of)?;
    S::from_values(&values).map_err(|e| e.respelled(&given))
}

/// A section without cross-field constraints.
pub fn no_check<T>(_: &T) -> Result<()> {
    Ok(())
}

/// Declares a [`Section`]: a struct of parameters, each with its type, default and [`Key`].
///
/// ```ignore
/// params! {
///     /// Parameters of the beam model.
///     pub struct BeamModelParams {
///         check = check_beam;
///         /// Hit weight.
///         z_hit: f64 = 0.8 => Key::new("z_hit").closed(0.0, 1.0),
///     }
/// }
/// ```
#[macro_export]
macro_rules! params {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            check = $check:expr;
            $(
                $(#[doc = $doc:expr])*
                $field:ident : $ty:ty = $default:expr => $key:expr,
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        $vis struct $name {
            $( $(#[doc = $doc])* pub $field: $ty, )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $crate::config::Section for $name {
            const NAME: &'static str = stringify!($name);

            fn keys() -> &'static [$crate::config::KeyInfo] {
                static KEYS: std::sync::LazyLock<Vec<$crate::config::KeyInfo>> =
                    std::sync::LazyLock::new(|| {
                        let d = <$name as Default>::default();
                        vec![$(
                            $crate::config::KeyInfo {
                                key: $key,
                                doc: $crate::config::join_doc(&[$($doc),*]),
                                default: $crate::config::ConfigType::to_value(&d.$field),
                                section: stringify!($name),
                            },
                        )*]
                    });
                &KEYS
            }

            fn from_values(values: &$crate::config::Values) -> $crate::Result<Self> {
                let d = <$name as Default>::default();
                let s = $name {
                    $( $field: values.read(&$key, d.$field)?, )*
                };
                $crate::config::Section::validate(&s)?;
                Ok(s)
            }

            fn values(&self) -> Vec<(&'static str, $crate::config::ConfigValue)> {
                vec![$( (($key).name, $crate::config::ConfigType::to_value(&self.$field)), )*]
            }

            fn validate(&self) -> $crate::Result<()> {
                $( $crate::config::ConfigType::check(&self.$field, &$key)?; )*
                let check: fn(&$name) -> $crate::Result<()> = $check;
                check(self)
            }
        }
    };
}
