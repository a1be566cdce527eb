//! The value store and the schema (the table of every key) it is checked against.

use std::collections::BTreeMap;

use super::key::Key;
use super::row::{KeyInfo, KeysFn};
use super::value::{ConfigType, ConfigValue};
use crate::error::{Error, Result};

/// The values set explicitly, by canonical key, each already checked against its key (type,
/// range, choices) and normalised (integers as `Int`, names canonical). Keys left unset take the
/// default of the section that reads them, so model-dependent defaults live in one place: the
/// model's parameter struct.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Values {
    set: BTreeMap<&'static str, ConfigValue>,
}

impl Values {
    /// The value set for a canonical key, if any.
    pub fn get(&self, canonical: &str) -> Option<&ConfigValue> {
        self.set.get(canonical)
    }
    /// Stores a checked, normalised value.
    pub(crate) fn insert(&mut self, canonical: &'static str, v: ConfigValue) {
        self.set.insert(canonical, v);
    }
    /// Removes a value (back to the default).
    pub fn remove(&mut self, canonical: &str) {
        self.set.remove(canonical);
    }
    /// The set values in key order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &ConfigValue)> {
        self.set.iter().map(|(k, v)| (*k, v))
    }
    /// The typed value of `key`: the one set, else `default`.
    pub fn read<T: ConfigType>(&self, key: &Key, default: T) -> Result<T> {
        match self.set.get(key.name) {
            Some(v) => T::from_value(key, v),
            None => Ok(default),
        }
    }
}

/// Every key of a configuration, from the tables of its sections.
#[derive(Debug)]
pub struct Schema {
    /// Every row of every section, in registration order (a key owned by several sections, such
    /// as `z_hit`, has one row per section, each with that section's default).
    rows: Vec<&'static KeyInfo>,
    /// Keys accepted and reported as ignored (ROS plumbing).
    ignored: &'static [&'static str],
}

impl Schema {
    /// A schema over these sections' tables. Rows of the same key in several sections must agree
    /// on everything but the default and the doc (checked by the crate's tests).
    pub fn new(sections: &[KeysFn], ignored: &'static [&'static str]) -> Schema {
        // A section shared by several models (the likelihood field's) is listed once.
        let mut seen: Vec<&'static str> = Vec::new();
        let mut rows = Vec::new();
        for f in sections {
            let table = f();
            if let Some(first) = table.first() {
                if seen.contains(&first.section) {
                    continue;
                }
                seen.push(first.section);
            }
            rows.extend(table.iter());
        }
        Schema { rows, ignored }
    }

    /// Every row.
    pub fn rows(&self) -> &[&'static KeyInfo] {
        &self.rows
    }

    /// One row per key, in first-registration order.
    pub fn keys(&self) -> Vec<&'static KeyInfo> {
        let mut out: Vec<&'static KeyInfo> = Vec::new();
        for r in &self.rows {
            if !out.iter().any(|o| o.key.name == r.key.name) {
                out.push(r);
            }
        }
        out
    }

    /// The first row of the key spelled `name` (canonical or alias).
    pub fn lookup(&self, name: &str) -> Option<&'static KeyInfo> {
        self.rows.iter().copied().find(|r| r.key.matches(name))
    }

    /// The row of `name` in the section `section`, if that section owns it.
    pub fn row_in(&self, name: &str, section: &str) -> Option<&'static KeyInfo> {
        self.rows.iter().copied().find(|r| r.section == section && r.key.matches(name))
    }

    /// Whether `name` is a known ROS plumbing key.
    pub fn is_ignored(&self, name: &str) -> bool {
        self.ignored.contains(&name)
    }

    /// The ignored ROS plumbing keys.
    pub fn ignored(&self) -> &'static [&'static str] {
        self.ignored
    }

    /// `value` checked against `row` and normalised ([`normalise`]).
    pub fn normalise(&self, row: &KeyInfo, value: &ConfigValue) -> Result<ConfigValue> {
        normalise(row, value)
    }

    /// The known spelling closest to `name` ([`nearest`]), for "did you mean" messages.
    pub fn nearest(&self, name: &str) -> Option<&'static str> {
        nearest(
            name,
            self.rows
                .iter()
                .flat_map(|r| std::iter::once(r.key.name).chain(r.key.aliases.iter().copied())),
        )
    }
}

/// `value` checked against `row` (type, range, choices) and normalised to the type of the row's
/// default (integers as `Int`, names canonical).
pub fn normalise(row: &KeyInfo, value: &ConfigValue) -> Result<ConfigValue> {
    {
        let key = &row.key;
        Ok(match &row.default {
            ConfigValue::Bool(_) => ConfigValue::Bool(bool::from_value(key, value)?),
            ConfigValue::Float(_) => ConfigValue::Float(f64::from_value(key, value)?),
            ConfigValue::Int(_) => {
                let i = match value {
                    // Seeds and counts may be given as numbers with a zero fraction.
                    ConfigValue::Int(i) => *i,
                    other => u64::from_value(key, other)? as i64,
                };
                key.check_number(i as f64).map_err(|e| match (e, value) {
                    (Error::Config { key, reason, .. }, v) => {
                        Error::Config { key, reason, value: Some(v.to_string()) }
                    }
                    (e, _) => e,
                })?;
                if let ConfigValue::Float(x) = value {
                    if x.fract() != 0.0 {
                        return Err(Error::config_value(
                            key.name,
                            format!("expected an integer, got {x}"),
                            x.to_string(),
                        ));
                    }
                }
                ConfigValue::Int(i)
            }
            ConfigValue::Str(_) => match value {
                ConfigValue::Str(s) if key.choices.is_some() => {
                    ConfigValue::Str(key.canonical_choice(s)?.to_string())
                }
                ConfigValue::Str(s) => ConfigValue::Str(s.clone()),
                other => {
                    return Err(Error::config_value(
                        key.name,
                        format!("expected one of {}, got {other}", key.valid_text()),
                        other.to_string(),
                    ))
                }
            },
            ConfigValue::Floats(d) => {
                let bad = || {
                    Error::config_value(
                        key.name,
                        format!("expected a list of {} numbers, got {value}", d.len()),
                        value.to_string(),
                    )
                };
                match value {
                    ConfigValue::Floats(v) if v.len() == d.len() => {
                        v.iter().try_for_each(|&x| key.check_number(x))?;
                        value.clone()
                    }
                    _ => return Err(bad()),
                }
            }
            // An optional parameter: the section that reads it checks its type.
            ConfigValue::Null => value.clone(),
        })
    }
}

/// What [`values_of`] returns: the values set, and each key as given with its canonical name.
pub type GivenValues = (Values, Vec<(String, &'static str)>);

/// The values of `pairs` (any spelling of a key of `rows`), each checked against its row and
/// normalised, by canonical name; and each key as given with its canonical name, for errors
/// raised later under the canonical name ([`Error::respelled`]). An unknown key is an error
/// naming it, what it is not a parameter of (`of`: `"the beam model"`), the keys and the nearest.
pub fn values_of<I, K>(rows: &[&'static KeyInfo], pairs: I, of: &str) -> Result<GivenValues>
where
    I: IntoIterator<Item = (K, ConfigValue)>,
    K: AsRef<str>,
{
    let mut values = Values::default();
    let mut given: Vec<(String, &'static str)> = Vec::new();
    for (key, value) in pairs {
        let key = key.as_ref();
        let row = rows.iter().copied().find(|r| r.key.matches(key)).ok_or_else(|| {
            let names: Vec<&str> = rows.iter().map(|r| r.key.name).collect();
            let spellings = rows
                .iter()
                .flat_map(|r| std::iter::once(r.key.name).chain(r.key.aliases.iter().copied()));
            let hint = nearest(key, spellings)
                .map(|n| format!("; did you mean `{n}`?"))
                .unwrap_or_default();
            Error::config(key, format!("not a parameter of {of} ({}){hint}", names.join(", ")))
        })?;
        let v = normalise(row, &value).map_err(|e| e.spelled(key, row.key.name))?;
        values.insert(row.key.name, v);
        given.push((key.to_string(), row.key.name));
    }
    Ok((values, given))
}

/// The candidate closest to `name` by edit distance, if within a third of its length (at least
/// 2 edits): what "did you mean" messages suggest.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let mut best: Option<(usize, &'a str)> = None;
    for cand in candidates {
        let d = edit_distance(name, cand);
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, cand));
        }
    }
    let limit = (name.chars().count() / 3).max(2);
    best.filter(|(d, _)| *d <= limit).map(|(_, c)| c)
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_by_hand() {
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("min_partciles", "min_particles"), 2);
        assert_eq!(edit_distance("same", "same"), 0);
    }
}
