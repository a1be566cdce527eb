//! Key descriptors: one row of the configuration table per parameter.

use crate::error::{Error, Result};

/// One end of a numeric key's valid interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Limit {
    /// No limit on this side (the value must still be finite).
    None,
    /// The bound is included.
    Closed(f64),
    /// The bound is excluded.
    Open(f64),
}

/// Which section of the documentation a key belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Group {
    /// Particle count, KLD-sampling, update gating, resampling, recovery.
    Filter,
    /// The odometry motion models.
    Motion,
    /// Observation models, laser limits, beam selection, ray casting.
    Observation,
    /// Seed and threads.
    Runtime,
}

impl Group {
    /// The heading in `docs/config.md`.
    pub fn title(self) -> &'static str {
        match self {
            Group::Filter => "Particle filter",
            Group::Motion => "Motion model",
            Group::Observation => "Observation model and beam selection",
            Group::Runtime => "Runtime",
        }
    }
}

/// The ROS 1 amcl counterpart of a key, for the docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ros1 {
    /// ROS 1 amcl has no such parameter (ours, or nav2 only).
    None,
    /// The same name in ROS 1, with ROS 1's default as written in its docs.
    Same(&'static str),
    /// Another name in ROS 1 (accepted as an alias), with ROS 1's default.
    Named(&'static str, &'static str),
}

/// The valid names of a string key: `(canonical name, accepted aliases)` per choice.
pub type Choices = fn() -> Vec<(&'static str, &'static [&'static str])>;

/// A configuration key: its names, unit, valid values and documentation. Built with the `const`
/// methods, e.g. `Key::new("pf_err").ros1_named("kld_err", "0.01").open(0.0, 1.0)`; the doc
/// text, the default and the owning section are attached by the `params!` table that lists it.
#[derive(Debug, Clone, Copy)]
pub struct Key {
    /// The canonical name (nav2_amcl's where one exists).
    pub name: &'static str,
    /// Other accepted spellings (ROS 1 names, the Python keyword of a model class).
    pub aliases: &'static [&'static str],
    /// ROS 1 amcl's counterpart.
    pub ros1: Ros1,
    /// nav2_amcl's default where ours differs on purpose (shown in the docs).
    pub nav2_default: Option<&'static str>,
    /// The SI unit (or `-`, `beams`, `updates`, …).
    pub unit: &'static str,
    /// Lower limit of a numeric key.
    pub lo: Limit,
    /// Upper limit of a numeric key.
    pub hi: Limit,
    /// Valid names of a string key: `(canonical, aliases)` per choice; `None` for free strings,
    /// numbers and booleans.
    pub choices: Option<Choices>,
    /// A constraint involving other keys, in words, for the docs (checked by the section).
    pub also: &'static str,
    /// The documentation section.
    pub group: Group,
}

impl PartialEq for Key {
    /// Equal descriptors: the same names, unit, limits, docs data and the same choices (compared
    /// by their lists, not by function address).
    fn eq(&self, o: &Key) -> bool {
        self.name == o.name
            && self.aliases == o.aliases
            && self.ros1 == o.ros1
            && self.nav2_default == o.nav2_default
            && self.unit == o.unit
            && self.lo == o.lo
            && self.hi == o.hi
            && self.choices.map(|f| f()) == o.choices.map(|f| f())
            && self.also == o.also
            && self.group == o.group
    }
}

impl Key {
    /// A key with this canonical name, no aliases, no limits.
    pub const fn new(name: &'static str) -> Key {
        Key {
            name,
            aliases: &[],
            ros1: Ros1::None,
            nav2_default: None,
            unit: "-",
            lo: Limit::None,
            hi: Limit::None,
            choices: None,
            also: "",
            group: Group::Observation,
        }
    }
    /// Other accepted spellings.
    pub const fn aliases(mut self, aliases: &'static [&'static str]) -> Key {
        self.aliases = aliases;
        self
    }
    /// Same name in ROS 1, with its ROS 1 default.
    pub const fn ros1(mut self, default: &'static str) -> Key {
        self.ros1 = Ros1::Same(default);
        self
    }
    /// Another name in ROS 1 (also add it to the aliases), with its ROS 1 default.
    pub const fn ros1_named(mut self, name: &'static str, default: &'static str) -> Key {
        self.ros1 = Ros1::Named(name, default);
        self
    }
    /// nav2's default, where ours differs.
    pub const fn nav2(mut self, default: &'static str) -> Key {
        self.nav2_default = Some(default);
        self
    }
    /// The unit.
    pub const fn unit(mut self, unit: &'static str) -> Key {
        self.unit = unit;
        self
    }
    /// Valid values `[lo, hi]`.
    pub const fn closed(mut self, lo: f64, hi: f64) -> Key {
        self.lo = Limit::Closed(lo);
        self.hi = Limit::Closed(hi);
        self
    }
    /// Valid values `(lo, hi)`.
    pub const fn open(mut self, lo: f64, hi: f64) -> Key {
        self.lo = Limit::Open(lo);
        self.hi = Limit::Open(hi);
        self
    }
    /// Valid values `≥ lo`.
    pub const fn at_least(mut self, lo: f64) -> Key {
        self.lo = Limit::Closed(lo);
        self
    }
    /// Valid values `> lo`.
    pub const fn above(mut self, lo: f64) -> Key {
        self.lo = Limit::Open(lo);
        self
    }
    /// Valid values `≤ hi`.
    pub const fn at_most(mut self, hi: f64) -> Key {
        self.hi = Limit::Closed(hi);
        self
    }
    /// Valid names.
    pub const fn choices(mut self, choices: Choices) -> Key {
        self.choices = Some(choices);
        self
    }
    /// A cross-key constraint, in words.
    pub const fn also(mut self, also: &'static str) -> Key {
        self.also = also;
        self
    }
    /// The documentation section.
    pub const fn group(mut self, group: Group) -> Key {
        self.group = group;
        self
    }

    /// Whether `name` is this key's canonical name or one of its aliases.
    pub fn matches(&self, name: &str) -> bool {
        self.name == name || self.aliases.contains(&name)
    }

    /// Checks a number against the limits (and finiteness).
    pub fn check_number(&self, x: f64) -> Result<()> {
        let lo_ok = match self.lo {
            Limit::None => true,
            Limit::Closed(l) => x >= l,
            Limit::Open(l) => x > l,
        };
        let hi_ok = match self.hi {
            Limit::None => true,
            Limit::Closed(h) => x <= h,
            Limit::Open(h) => x < h,
        };
        if x.is_finite() && lo_ok && hi_ok {
            Ok(())
        } else {
            let unit = match self.unit {
                "-" | "" => String::new(),
                u => format!(" [{u}]"),
            };
            Err(Error::config_value(
                self.name,
                format!("must be {}{unit}, got {x}", self.valid_text()),
                x.to_string(),
            ))
        }
    }

    /// The canonical spelling of a name among the choices (the name itself for a key without
    /// choices); an error naming the key and listing the choices otherwise.
    pub fn canonical_choice(&self, s: &str) -> Result<&'static str> {
        let Some(f) = self.choices else {
            return Err(Error::config_value(self.name, "takes no name", s.to_string()));
        };
        let c = f();
        match c.iter().find(|(name, aliases)| *name == s || aliases.contains(&s)) {
            Some((name, _)) => Ok(name),
            None => Err(Error::config_value(
                self.name,
                format!(
                    "unknown value {s:?}; expected one of {}",
                    c.iter().map(|n| n.0).collect::<Vec<_>>().join(", ")
                ),
                s.to_string(),
            )),
        }
    }

    /// Checks a name against the choices, if any.
    pub fn check_choice(&self, s: &str) -> Result<()> {
        match self.choices {
            Some(_) => self.canonical_choice(s).map(|_| ()),
            None => Ok(()),
        }
    }

    /// The valid values in words (`finite`, `≥ 1`, `(0, 1)`, `[0, 1]`, `> 0`, a list of names).
    pub fn valid_text(&self) -> String {
        if let Some(f) = self.choices {
            return f().iter().map(|n| n.0).collect::<Vec<_>>().join(", ");
        }
        let num = |x: f64| match x {
            2147483647.0 => "2³¹−1".to_string(),
            4294967295.0 => "2³²−1".to_string(),
            1e9 => "10⁹".to_string(),
            1e6 => "10⁶".to_string(),
            _ => format!("{x}"),
        };
        match (self.lo, self.hi) {
            (Limit::None, Limit::None) => "finite".to_string(),
            (Limit::Closed(l), Limit::None) => format!("finite and >= {}", num(l)),
            (Limit::Open(l), Limit::None) => format!("finite and > {}", num(l)),
            (Limit::None, Limit::Closed(h)) => format!("finite and <= {}", num(h)),
            (Limit::None, Limit::Open(h)) => format!("finite and < {}", num(h)),
            (lo, hi) => {
                let (a, l) = match lo {
                    Limit::Closed(l) => ('[', l),
                    Limit::Open(l) => ('(', l),
                    Limit::None => ('(', f64::NEG_INFINITY),
                };
                let (b, h) = match hi {
                    Limit::Closed(h) => (']', h),
                    Limit::Open(h) => (')', h),
                    Limit::None => (')', f64::INFINITY),
                };
                format!("in {a}{}, {}{b}", num(l), num(h))
            }
        }
    }
}
