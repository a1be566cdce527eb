//! The configuration machinery: one table of key descriptors, from which parsing, checking,
//! defaults and the documentation all come.
//!
//! - A [`Key`] describes one parameter: canonical (nav2) name, accepted aliases (ROS 1
//!   spellings), unit, valid range or names, the ROS 1 counterpart, nav2's default where ours
//!   differs, and its documentation group.
//! - A [`Section`] is a typed parameter struct declared with [`params!`](crate::params): one line
//!   per field gives its type, its default and its [`Key`]; the macro writes the struct, its
//!   `Default`, its table of [`KeyInfo`] rows, its construction from [`Values`] and its
//!   validation. Each observation model and motion model owns its section, so its keys,
//!   defaults and checks live beside the model (`sensor::BeamModelParams`, …).
//! - [`Values`] holds what a user set, checked and normalised against the [`Schema`] (the rows of
//!   every section of a configuration). The filter's configuration,
//!   [`filter::Config`](crate::filter::Config), is a [`Values`] over the schema of the filter,
//!   the beam selection and every registered model.

mod key;
mod row;
mod section;
mod store;
mod value;

pub use key::{Choices, Group, Key, Limit, Ros1};
pub use row::{KeyInfo, KeysFn};
pub use section::{join_doc, keys_of, no_check, section_from_pairs, Section};
pub use store::{nearest, normalise, values_of, GivenValues, Schema, Values};
pub use value::{ConfigType, ConfigValue, NamedEnum};

use crate::error::{Error, Result};

/// The row of a model registry `rows` registered as `name` or one of its aliases (`names`
/// gives a row's name and aliases); otherwise an error on the key `key` saying that `name` is
/// an unknown `what` and listing the names.
pub(crate) fn find_registered<'a, T>(
    rows: &'a [T],
    names: impl Fn(&T) -> (&'static str, &'static [&'static str]),
    name: &str,
    key: &str,
    what: &str,
) -> Result<&'a T> {
    let found = rows.iter().find(|r| {
        let (n, aliases) = names(r);
        n == name || aliases.contains(&name)
    });
    found.ok_or_else(|| {
        let all: Vec<&str> = rows.iter().map(|r| names(r).0).collect();
        let reason = format!("unknown {what} {name:?}; expected one of {}", all.join(", "));
        Error::config_value(key, reason, name)
    })
}
