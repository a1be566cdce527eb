//! The one validated configuration of the filter: key/value pairs over the table of every key
//! (the filter's own section, the beam selection, and the sections of every registered
//! observation and motion model), with ROS 1 amcl and nav2_amcl parameter names.
//!
//! Defaults are nav2_amcl's, with deliberate exceptions, each marked in its key's descriptor
//! (`nav2` default) and explained in `docs/config.md`: recovery is on (`recovery_alpha_slow`
//! 0.001, `recovery_alpha_fast` 0.1), `pf_z` is 3.0 (a real standard-normal quantile; amcl's
//! 0.99 is accepted and used as amcl uses it), and the beam model's mixture weights default to
//! values that sum to 1. `docs/config.md`'s parameter tables are [`Config::markdown`]'s output
//! (a test checks that they agree).

use std::collections::HashMap;
use std::sync::LazyLock;

use super::params::FilterParams;
use crate::config::{keys_of, ConfigValue, Group, KeyInfo, KeysFn, Ros1, Schema, Section, Values};
use crate::error::{Error, Result};
use crate::motion::registry as motion_registry;
use crate::motion::DynMotionModel;
use crate::motion::MotionEntry;
use crate::raycast::RayCastParams;
use crate::sensor::registry as sensor_registry;
use crate::sensor::ModelEntry;
use crate::sensor::{Combine, CombineParams, SelectionParams, Selector};

/// Keys of ROS 1 amcl and nav2 that no component of sievemcl reads (rclpy's `use_sim_time`,
/// ROS 1's map-topic and GUI switches, service introspection): accepted and reported as
/// ignored, not as unknown. The ROS node's own keys (frames, topics, the initial pose, …) are
/// the node's: declared in `ros/sievemcl_ros/sievemcl_ros/params.py`, never here.
pub const IGNORED_KEYS: &[&str] = &[
    "first_map_only_",
    "gui_publish_rate",
    "introspection_mode",
    "initial_pose",
    "initial_pose_a",
    "initial_pose_x",
    "initial_pose_y",
    "receive_map_topic",
    "restore_defaults",
    "service_introspection_mode",
    "use_map_topic",
    "use_sim_time",
];

/// The sections of the configuration: the filter's, the beam selection's, then those of every
/// registered observation model and motion model, in registry order.
fn sections() -> Vec<KeysFn> {
    let mut s: Vec<KeysFn> = vec![
        keys_of::<FilterParams>,
        keys_of::<SelectionParams>,
        keys_of::<CombineParams>,
        keys_of::<RayCastParams>,
    ];
    for m in sensor_registry::MODELS {
        s.extend_from_slice(m.sections);
    }
    for m in motion_registry::MODELS {
        s.extend_from_slice(m.sections);
    }
    s
}

static SCHEMA: LazyLock<Schema> = LazyLock::new(|| Schema::new(&sections(), IGNORED_KEYS));

/// The canonical key for a spelling (canonical or alias), if it is a filter parameter.
pub fn canonical_key(key: &str) -> Option<&'static str> {
    SCHEMA.lookup(key).map(|r| r.key.name)
}

/// What [`Config::from_pairs`] did not use, and what it noticed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ConfigReport {
    /// Keys that are neither filter parameters nor known ROS plumbing, in input order.
    pub unknown_keys: Vec<String>,
    /// Known ROS plumbing keys ([`IGNORED_KEYS`]), in input order.
    pub ignored_keys: Vec<String>,
    /// One line per value that is used differently from how amcl would use it.
    pub warnings: Vec<String>,
}

impl ConfigReport {
    /// What a front end warns about, one message each: the unknown keys, then every warning;
    /// `source` (the file read, when there is one) named in each.
    pub fn messages(&self, source: Option<&str>) -> Vec<String> {
        let at = source.map(|s| format!(" in {s}")).unwrap_or_default();
        let unknown = (!self.unknown_keys.is_empty()).then(|| {
            let keys = self.unknown_keys.join(", ");
            format!("sievemcl.Config: unknown parameter(s){at}, ignored: {keys}")
        });
        let warnings = self.warnings.iter().map(|w| format!("sievemcl.Config{at}: {w}"));
        unknown.into_iter().chain(warnings).collect()
    }
}

impl std::fmt::Display for Config {
    /// `Config(key=value, …)`: the parameters whose value in effect is not the default's.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let d = Config::default();
        let changed = self.entries().into_iter().filter(|(k, v)| d.get(k).as_ref() != Some(v));
        let changed: Vec<String> = changed.map(|(k, v)| format!("{k}={v}")).collect();
        write!(f, "Config({})", changed.join(", "))
    }
}

/// The filter's configuration: the values set (canonical keys, checked), over the defaults of
/// the sections that read them. Build it from pairs with [`Config::from_pairs`] (parameter
/// files: unknown keys are reported) or [`Config::from_pairs_strict`] (keyword arguments:
/// unknown keys are errors naming the nearest key), or with [`Config::with`]; read typed
/// sections with [`Config::filter`], [`Config::selection`], [`Config::section`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Config {
    values: Values,
}

impl Config {
    /// The table of every key.
    pub fn schema() -> &'static Schema {
        &SCHEMA
    }

    /// Builds a validated configuration from `(key, value)` pairs over the defaults.
    ///
    /// Keys may be nav2 names, ROS 1 names (`laser_z_hit`, `odom_alpha1`, `kld_err`, …) or ours.
    /// A parameter given twice under different spellings with different values is an error;
    /// unknown keys and ROS plumbing keys are returned in the [`ConfigReport`].
    pub fn from_pairs<I, K>(pairs: I) -> Result<(Config, ConfigReport)>
    where
        I: IntoIterator<Item = (K, ConfigValue)>,
        K: AsRef<str>,
    {
        Config::default().merged(pairs, false)
    }

    /// As [`from_pairs`](Self::from_pairs), but an unknown key is an error naming the nearest
    /// valid key (for keyword arguments and command-line overrides, where a misspelling is a
    /// mistake; parameter files carry other nodes' keys).
    pub fn from_pairs_strict<I, K>(pairs: I) -> Result<(Config, ConfigReport)>
    where
        I: IntoIterator<Item = (K, ConfigValue)>,
        K: AsRef<str>,
    {
        Config::default().merged(pairs, true)
    }

    /// A copy with the pairs applied over this configuration's values (the same rules as
    /// [`from_pairs`](Self::from_pairs), strict about unknown keys if `strict`), validated.
    pub fn merged<I, K>(&self, pairs: I, strict: bool) -> Result<(Config, ConfigReport)>
    where
        I: IntoIterator<Item = (K, ConfigValue)>,
        K: AsRef<str>,
    {
        let mut cfg = self.clone();
        let mut report = ConfigReport::default();
        let mut seen: HashMap<&'static str, (String, ConfigValue)> = HashMap::new();
        for (key, value) in pairs {
            let key = key.as_ref();
            let Some(row) = SCHEMA.lookup(key) else {
                if SCHEMA.is_ignored(key) {
                    report.ignored_keys.push(key.to_string());
                } else if strict {
                    return Err(unknown_key(key));
                } else {
                    report.unknown_keys.push(key.to_string());
                }
                continue;
            };
            let canon = row.key.name;
            if let Some((prev_key, prev)) = seen.get(canon) {
                if *prev != value {
                    return Err(Error::config_value(
                        key,
                        format!(
                            "given twice with different values: `{prev_key}` = {prev} and \
                             `{key}` = {value}"
                        ),
                        value.to_string(),
                    ));
                }
                continue;
            }
            let v = SCHEMA.normalise(row, &value).map_err(|e| e.spelled(key, canon))?;
            cfg.values.insert(canon, v);
            seen.insert(canon, (key.to_string(), value));
        }
        // Errors of cross-key checks name the key as the user spelled it (`kld_z`, not `pf_z`).
        cfg.validate().map_err(|e| match &e {
            Error::Config { key, .. } => match seen.get(key.as_str()) {
                Some((given, _)) if given != key => e.clone().spelled(given, key),
                _ => e,
            },
            _ => e,
        })?;
        report.warnings = cfg.warnings();
        Ok((cfg, report))
    }

    /// Sets one parameter (any spelling), checking its type and range; cross-key rules are
    /// checked by [`validate`](Self::validate). An unknown key is an error naming the nearest.
    pub fn set(&mut self, key: &str, value: impl Into<ConfigValue>) -> Result<()> {
        let row = SCHEMA.lookup(key).ok_or_else(|| unknown_key(key))?;
        let v = SCHEMA.normalise(row, &value.into()).map_err(|e| e.spelled(key, row.key.name))?;
        self.values.insert(row.key.name, v);
        Ok(())
    }

    /// This configuration with one parameter set ([`set`](Self::set)), for building in Rust:
    /// `Config::default().with("laser_model_type", "beam")?.with("max_particles", 5000)?`.
    pub fn with(mut self, key: &str, value: impl Into<ConfigValue>) -> Result<Self> {
        self.set(key, value)?;
        Ok(self)
    }

    /// Resets a parameter (any spelling) to its default.
    pub fn unset(&mut self, key: &str) {
        if let Some(row) = SCHEMA.lookup(key) {
            self.values.remove(row.key.name);
        }
    }

    /// The values set explicitly.
    pub fn values(&self) -> &Values {
        &self.values
    }

    /// Whether a parameter (any spelling) was set explicitly.
    pub fn is_set(&self, key: &str) -> bool {
        SCHEMA.lookup(key).is_some_and(|r| self.values.get(r.key.name).is_some())
    }

    /// The filter's own parameters.
    pub fn filter(&self) -> Result<FilterParams> {
        FilterParams::from_values(&self.values)
    }

    /// The beam-selection parameters.
    pub fn selection(&self) -> Result<SelectionParams> {
        SelectionParams::from_values(&self.values)
    }

    /// Any section, read from this configuration.
    pub fn section<S: Section>(&self) -> Result<S> {
        S::from_values(&self.values)
    }

    /// The registry entry of the configured observation model.
    pub fn model(&self) -> Result<&'static ModelEntry> {
        let name = match self.values.get("laser_model_type") {
            Some(ConfigValue::Str(s)) => s.clone(),
            _ => FilterParams::default().laser_model_type,
        };
        sensor_registry::find(&name)
    }

    /// The registry entry of the configured motion model.
    pub fn motion(&self) -> Result<&'static MotionEntry> {
        let name = match self.values.get("robot_model_type") {
            Some(ConfigValue::Str(s)) => s.clone(),
            _ => FilterParams::default().robot_model_type,
        };
        motion_registry::find(&name)
    }

    /// The configured motion model, built.
    pub fn motion_model(&self) -> Result<Box<dyn DynMotionModel>> {
        (self.motion()?.build)(&self.values)
    }

    /// The ray-casting parameters.
    pub fn raycast(&self) -> Result<RayCastParams> {
        self.section::<RayCastParams>()
    }

    /// The combination rule in effect for the configured model.
    pub fn combine(&self) -> Result<Combine> {
        let c = self.section::<CombineParams>()?.resolve(self.model()?.auto_combine);
        c.validate()?;
        Ok(c)
    }

    /// The beam selector for the configured model.
    pub fn selector(&self) -> Result<Selector> {
        let m = self.model()?;
        let sigma = m.f64_value(&self.values, "sigma_hit").unwrap_or(0.2);
        Selector::new(&self.selection()?, m.stride, sigma)
    }

    /// Checks every value in effect: the filter's, the selection's, the configured models'.
    pub fn validate(&self) -> Result<()> {
        self.filter()?;
        self.model()?.validate(&self.values)?;
        self.motion_model()?;
        self.selector()?;
        self.combine()?;
        self.raycast()?;
        Ok(())
    }

    /// Whether augmented-MCL recovery is on (`recovery_alpha_slow > 0`).
    pub fn recovery_enabled(&self) -> bool {
        self.filter().is_ok_and(|f| f.recovery_alpha_slow > 0.0)
    }

    /// The value in effect for a key (any spelling): the value set, else the default of the
    /// configured observation or motion model if it owns the key, else the first section's
    /// default. `None` for an unknown key.
    pub fn get(&self, key: &str) -> Option<ConfigValue> {
        let row = SCHEMA.lookup(key)?;
        let name = row.key.name;
        if let Some(v) = self.values.get(name) {
            return Some(v.clone());
        }
        if let Some(v) = self.model().ok().and_then(|m| m.value(&self.values, name)) {
            return Some(v);
        }
        if let Ok(m) = self.motion() {
            for f in m.sections {
                if let Some(r) = f().iter().find(|r| r.key.name == name) {
                    return Some(r.default.clone());
                }
            }
        }
        Some(row.default.clone())
    }

    /// Every canonical key with its value in effect, in table order.
    pub fn entries(&self) -> Vec<(&'static str, ConfigValue)> {
        SCHEMA.keys().iter().filter_map(|r| self.get(r.key.name).map(|v| (r.key.name, v))).collect()
    }

    /// Values that sievemcl uses differently from amcl, one line each (also in the
    /// [`ConfigReport`] of [`from_pairs`](Self::from_pairs)).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.model().is_ok_and(|m| m.name == "beam") {
            let w: Vec<f64> = ["z_hit", "z_short", "z_max", "z_rand"]
                .iter()
                .filter_map(|k| match self.get(k) {
                    Some(ConfigValue::Float(x)) => Some(x),
                    _ => None,
                })
                .collect();
            let sum: f64 = w.iter().sum();
            if w.len() == 4 && (sum - 1.0).abs() > 1e-6 && sum > 0.0 {
                let n: Vec<String> = w.iter().map(|x| format!("{:.4}", x / sum)).collect();
                out.push(format!(
                    "z_hit + z_short + z_max + z_rand = {sum} (amcl uses the weights as given); \
                     the beam model uses them divided by their sum: {}",
                    n.join(", ")
                ));
            }
        }
        out
    }

    /// The parameter tables of `docs/config.md`, one per [`Group`], generated from the key
    /// table (key, ROS 1 name (default), unit, default, valid values, meaning), and the tables of
    /// the registered motion and observation models.
    pub fn markdown() -> String {
        let mut out = String::new();
        for group in [Group::Filter, Group::Motion, Group::Observation, Group::Runtime] {
            if group == Group::Observation {
                out.push_str("`robot_model_type` values (the motion registry):\n\n");
                out.push_str("| value | also accepted | keys | model |\n|---|---|---|---|\n");
                for m in motion_registry::MODELS {
                    out.push_str(&model_row(m.name, m.aliases, m.sections, m.summary));
                }
                out.push('\n');
            }
            out.push_str(&format!("### {}\n\n", group.title()));
            out.push_str("| key | ROS 1 | unit | default | valid | meaning |\n");
            out.push_str("|---|---|---|---|---|---|\n");
            for r in SCHEMA.keys().into_iter().filter(|r| r.key.group == group) {
                out.push_str(&markdown_row(r));
            }
            out.push('\n');
        }
        out.push_str("`laser_model_type` values (the observation-model registry):\n\n");
        out.push_str("| value | also accepted | keys | model |\n|---|---|---|---|\n");
        for m in sensor_registry::MODELS {
            out.push_str(&model_row(m.name, m.aliases, m.sections, m.summary));
        }
        out
    }
}

fn model_row(name: &str, aliases: &[&str], sections: &[KeysFn], summary: &str) -> String {
    let q = |v: &[&str]| v.iter().map(|a| format!("`{a}`")).collect::<Vec<_>>().join(", ");
    let keys: Vec<&str> = sections.iter().flat_map(|f| f().iter().map(|r| r.key.name)).collect();
    format!("| `{name}` | {} | {} | {summary} |\n", q(aliases), q(&keys))
}

/// The error for an unknown key, naming the nearest valid one.
fn unknown_key(key: &str) -> Error {
    let hint = match SCHEMA.nearest(key) {
        Some(n) => format!("; did you mean `{n}`?"),
        None => String::new(),
    };
    Error::config(key, format!("not a parameter of sievemcl{hint}"))
}

fn fmt_value(v: &ConfigValue) -> String {
    match v {
        ConfigValue::Str(s) => format!("`{s}`"),
        ConfigValue::Float(x) if x.fract() == 0.0 && x.abs() < 1e15 => format!("{x:.1}"),
        other => other.to_string(),
    }
}

fn markdown_row(r: &KeyInfo) -> String {
    let k = &r.key;
    let ros1 = match k.ros1 {
        Ros1::None => "—".to_string(),
        Ros1::Same(d) => format!("`{}` ({d})", k.name),
        Ros1::Named(n, d) => format!("`{n}` ({d})"),
    };
    // Defaults of every section that owns the key (model-dependent defaults).
    let mut defaults: Vec<(String, Vec<&'static str>)> = Vec::new();
    for row in SCHEMA.rows().iter().filter(|x| x.key.name == k.name) {
        let owners = owners_of(row.section);
        let d = fmt_value(&row.default);
        match defaults.iter_mut().find(|(v, _)| *v == d) {
            Some((_, o)) => o.extend(owners),
            None => defaults.push((d, owners)),
        }
    }
    let mut default = match defaults.len() {
        1 => defaults[0].0.clone(),
        _ => defaults
            .iter()
            .map(|(d, o)| {
                let o: Vec<String> = o.iter().map(|n| format!("`{n}`")).collect();
                format!("{d} ({})", o.join(", "))
            })
            .collect::<Vec<_>>()
            .join("; "),
    };
    if let Some(n) = k.nav2_default {
        default = format!("**{default}** (nav2 {n})");
    }
    let mut valid = match r.default {
        ConfigValue::Bool(_) => "bool".to_string(),
        ConfigValue::Int(_) if k.lo == crate::config::Limit::None => "integer".to_string(),
        _ => k.valid_text().replace(">=", "≥").replace("<=", "≤"),
    };
    if let Some(f) = k.choices {
        valid = f().iter().map(|(n, _)| format!("`{n}`")).collect::<Vec<_>>().join(", ");
    }
    if !k.also.is_empty() {
        valid = format!("{valid}; {}", k.also.replace(">=", "≥"));
    }
    let aliases: Vec<&&str> =
        k.aliases.iter().filter(|a| !matches!(k.ros1, Ros1::Named(n, _) if n == **a)).collect();
    let mut meaning = r.doc.clone();
    if !aliases.is_empty() {
        let a: Vec<String> = aliases.iter().map(|a| format!("`{a}`")).collect();
        meaning = format!("{meaning} Also accepted: {}.", a.join(", "));
    }
    // A `|` in the text would end the table cell.
    let meaning = meaning.replace('|', "\\|");
    format!("| `{}` | {ros1} | {} | {default} | {valid} | {meaning} |\n", k.name, k.unit)
}

/// The models whose sections include `section` (for model-dependent defaults in the docs).
fn owners_of(section: &str) -> Vec<&'static str> {
    let mut out: Vec<&'static str> = Vec::new();
    for m in sensor_registry::MODELS {
        if m.sections.iter().any(|f| f().first().is_some_and(|r| r.section == section)) {
            out.push(m.name);
        }
    }
    for m in motion_registry::MODELS {
        if m.sections.iter().any(|f| f().first().is_some_and(|r| r.section == section)) {
            out.push(m.name);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(c: &Config, k: &str) -> f64 {
        match c.get(k) {
            Some(ConfigValue::Float(x)) => x,
            other => panic!("{k}: {other:?}"),
        }
    }

    #[test]
    fn defaults_validate_and_recovery_is_fit_gated() {
        let c = Config::default();
        c.validate().unwrap();
        // Augmented MCL off (as nav2 and ROS 1), the fit-gated global reset on.
        assert!(!c.recovery_enabled());
        let fp = c.filter().unwrap();
        assert!(fp.recovery_fit_threshold > 0.0 && fp.selective_resampling);
        let z = |c: &Config| [f(c, "z_hit"), f(c, "z_short"), f(c, "z_max"), f(c, "z_rand")];
        // The likelihood field reads z_hit and z_rand only; z_short and z_max report the
        // defaults of the model that reads them.
        assert_eq!(z(&c), [0.5, 0.1, 0.05, 0.5]);
        let b = Config::default().with("laser_model_type", "beam").unwrap();
        b.validate().unwrap();
        assert_eq!(z(&b), [0.8, 0.1, 0.05, 0.05]);
        assert!(b.warnings().is_empty());
    }

    #[test]
    fn display_and_messages() {
        assert_eq!(Config::default().to_string(), "Config()");
        let c = Config::default().with("laser_model_type", "beam").unwrap();
        let c = c.with("max_particles", 3000).unwrap();
        // The beam model's z weights differ from the first section's (the likelihood field's).
        let text = "Config(max_particles=3000, laser_model_type=\"beam\", z_hit=0.8, z_rand=0.05)";
        assert_eq!(c.to_string(), text);
        let (_, r) =
            Config::from_pairs([("no_such_key", ConfigValue::Int(3)), ("z_hit", 0.9.into())])
                .unwrap();
        let r = ConfigReport { warnings: vec!["w".into()], ..r };
        assert_eq!(
            r.messages(Some("a.yaml")),
            [
                "sievemcl.Config: unknown parameter(s) in a.yaml, ignored: no_such_key",
                "sievemcl.Config in a.yaml: w",
            ]
        );
        assert_eq!(r.messages(None)[1], "sievemcl.Config: w");
        assert!(ConfigReport::default().messages(None).is_empty());
    }

    #[test]
    fn synonyms_and_conflicts() {
        let (c, r) = Config::from_pairs([
            ("laser_z_hit", ConfigValue::Float(0.7)),
            ("odom_alpha3", ConfigValue::Float(0.4)),
            ("kld_z", ConfigValue::Float(0.99)),
            ("odom_model_type", "omni-corrected".into()),
            ("gui_publish_rate", ConfigValue::Float(10.0)),
            ("no_such_key", ConfigValue::Int(3)),
            ("min_particles", ConfigValue::Float(100.0)),
        ])
        .unwrap();
        assert_eq!(c.get("z_hit"), Some(ConfigValue::Float(0.7)));
        assert_eq!(c.get("alpha3"), Some(ConfigValue::Float(0.4)));
        assert_eq!(c.filter().unwrap().pf_z, 0.99);
        assert_eq!(c.filter().unwrap().robot_model_type, "omni-corrected");
        assert_eq!(c.filter().unwrap().min_particles, 100);
        assert_eq!(c.get("min_particles"), Some(ConfigValue::Int(100)));
        assert_eq!(r.unknown_keys, vec!["no_such_key"]);
        assert_eq!(r.ignored_keys, vec!["gui_publish_rate"]);
        assert_eq!(c.get("kld_z"), Some(ConfigValue::Float(0.99)));
        let e = Config::from_pairs([
            ("z_hit", ConfigValue::Float(0.7)),
            ("laser_z_hit", ConfigValue::Float(0.6)),
        ])
        .unwrap_err();
        assert!(e.to_string().contains("laser_z_hit") && e.to_string().contains("twice"), "{e}");
        // Aliases of names resolve to the canonical name.
        let c = Config::default().with("robot_model_type", "differential").unwrap();
        assert_eq!(c.get("robot_model_type"), Some("diff-corrected".into()));
    }

    #[test]
    fn errors_name_the_key_and_the_value() {
        let cases: Vec<(&str, ConfigValue)> = vec![
            ("min_particles", ConfigValue::Int(-1)),
            ("pf_err", ConfigValue::Float(1.5)),
            ("odom_model_type", "tank".into()),
            ("laser_model_type", "sonar".into()),
            ("beam_selection", "random".into()),
            ("sigma_hit", ConfigValue::Float(0.0)),
            ("resample_interval", ConfigValue::Int(0)),
            ("do_beamskip", ConfigValue::Int(1)),
            ("raycast_method", "magic".into()),
            ("recovery_alpha_slow", ConfigValue::Float(0.5)),
            ("max_particles", ConfigValue::Int(1_000_000_000)),
            ("min_particles", ConfigValue::Float(10.5)),
        ];
        for (k, v) in cases {
            let e = Config::from_pairs([(k, v.clone())]).unwrap_err();
            let msg = e.to_string();
            let named = msg.contains(k)
                || (k == "recovery_alpha_slow" && msg.contains("recovery_alpha_fast"));
            assert!(named, "{k} = {v}: {msg}");
            assert!(matches!(e, Error::Config { .. }));
        }
        let Error::Config { value, .. } =
            Config::from_pairs([("pf_err", ConfigValue::Float(1.5))]).unwrap_err()
        else {
            panic!()
        };
        assert_eq!(value.as_deref(), Some("1.5"));
        let e = Config::from_pairs([("max_particles", ConfigValue::Int(10))]).unwrap_err();
        assert!(e.to_string().contains("max_particles"));
    }

    #[test]
    fn numbers_written_as_strings_are_numbers() {
        // PyYAML reads `5e-2` and `1e3` (no dot) as strings; ROS reads them as numbers.
        let (c, _) = Config::from_pairs([
            ("pf_err", ConfigValue::from("5e-2")),
            ("min_particles", ConfigValue::from("1e3")),
            ("max_particles", ConfigValue::from("2000")),
        ])
        .unwrap();
        assert_eq!(c.filter().unwrap().pf_err, 0.05);
        assert_eq!(c.filter().unwrap().min_particles, 1000);
    }

    #[test]
    fn strict_keys_suggest_the_nearest() {
        let e = Config::from_pairs_strict([("min_partciles", ConfigValue::Int(10))]).unwrap_err();
        assert!(e.to_string().contains("did you mean `min_particles`"), "{e}");
        let e = Config::default().with("laser_z_hti", 0.5).unwrap_err();
        assert!(e.to_string().contains("laser_z_hit"), "{e}");
        // Plumbing keys are ignored in strict mode too.
        assert!(Config::from_pairs_strict([("introspection_mode", ConfigValue::from("disabled"))])
            .is_ok());
    }

    #[test]
    fn ros1_beam_weights_load_with_a_warning() {
        let (c, r) = Config::from_pairs([
            ("laser_model_type", ConfigValue::from("beam")),
            ("laser_z_hit", ConfigValue::Float(0.95)),
        ])
        .unwrap();
        assert_eq!(r.warnings.len(), 1, "{r:?}");
        assert!(r.warnings[0].contains("1.15"), "{}", r.warnings[0]);
        c.validate().unwrap();
    }

    #[test]
    fn every_key_round_trips() {
        let c = Config::default();
        for (k, v) in c.entries() {
            let (c2, r) = Config::from_pairs([(k, v.clone())]).unwrap();
            assert!(r.unknown_keys.is_empty());
            assert_eq!(c2.get(k), Some(v), "{k}");
        }
        assert_eq!(c.entries().len(), Config::schema().keys().len());
    }

    #[test]
    fn shared_keys_agree_across_sections() {
        let s = Config::schema();
        for r in s.rows() {
            let first = s.lookup(r.key.name).unwrap();
            assert_eq!(first.key, r.key, "{} in {} and {}", r.key.name, first.section, r.section);
        }
        // No alias names another key.
        for r in s.keys() {
            for a in r.key.aliases {
                assert_eq!(s.lookup(a).unwrap().key.name, r.key.name, "{a}");
            }
        }
    }

    #[test]
    fn merged_overrides_and_keeps_model_defaults() {
        let (c, _) = Config::from_pairs([("laser_model_type", ConfigValue::from("beam"))]).unwrap();
        let (d, _) =
            c.merged([("laser_model_type", ConfigValue::from("likelihood_field"))], true).unwrap();
        // z weights left unset follow the model.
        assert_eq!(f(&d, "z_rand"), 0.5);
        let (e, _) = d.merged([("max_particles", ConfigValue::Int(3000))], true).unwrap();
        assert_eq!(e.filter().unwrap().max_particles, 3000);
        assert_eq!(e.get("laser_model_type"), Some("likelihood_field".into()));
    }

    #[test]
    fn markdown_lists_every_key() {
        let md = Config::markdown();
        for r in Config::schema().keys() {
            assert!(md.contains(&format!("| `{}` |", r.key.name)), "{}", r.key.name);
        }
    }
}
