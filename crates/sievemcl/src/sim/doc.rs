//! World descriptions as documents: what a world file holds once its reader has parsed it (the
//! YAML reader is Python's, `sievemcl/sim/worldfile.py`: the core reads no file format), checked
//! key by key into objects, and written back. The one place where a world file is checked: the
//! format is documented there.
//!
//! Errors are [`Error::World`] naming the object's index, its type once known, and the field
//! (`motion.speed`, `points[2]`); values are quoted as Python writes them, the language of the
//! files' readers.

use super::object::{Motion, MotionMode, Object};
use super::shapes::Shape;
use crate::config::NamedEnum;
use crate::error::{Error, Result};
use crate::geometry::Pose2;

/// A parsed document: YAML's (and JSON's) kinds of value, mappings keeping their order.
#[derive(Debug, Clone, PartialEq)]
pub enum Doc {
    /// No value (`null`, `~`, Python's `None`).
    Null,
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A floating-point number.
    Float(f64),
    /// A string.
    Str(String),
    /// A sequence.
    List(Vec<Doc>),
    /// A mapping with string keys, in order.
    Map(Vec<(String, Doc)>),
    /// Anything else, as its reader writes it (an integer past 64 bits, a non-string key's map).
    Other(String),
}

impl Doc {
    /// The value at `key` of a mapping (`None` for a missing key or not a mapping).
    pub fn get(&self, key: &str) -> Option<&Doc> {
        match self {
            Doc::Map(m) => m.iter().find(|(k, _)| k == key).map(|(_, v)| v),
            _ => None,
        }
    }

    /// The value at `key`, `None` for a missing key or a null value.
    fn given(&self, key: &str) -> Option<&Doc> {
        self.get(key).filter(|v| **v != Doc::Null)
    }

    /// The value as Python writes it (`repr`), for messages.
    pub fn repr(&self) -> String {
        match self {
            Doc::Null => "None".into(),
            Doc::Bool(b) => if *b { "True" } else { "False" }.into(),
            Doc::Int(i) => i.to_string(),
            Doc::Float(x) => format!("{x:?}"),
            Doc::Str(s) => format!("'{s}'"),
            Doc::List(v) => format!("[{}]", v.iter().map(Doc::repr).collect::<Vec<_>>().join(", ")),
            Doc::Map(m) => {
                let items: Vec<String> =
                    m.iter().map(|(k, v)| format!("'{k}': {}", v.repr())).collect();
                format!("{{{}}}", items.join(", "))
            }
            Doc::Other(s) => s.clone(),
        }
    }

    /// A list of numbers.
    fn floats(v: &[f64]) -> Doc {
        Doc::List(v.iter().map(|&x| Doc::Float(x)).collect())
    }

    /// A list of `[x, y]` points.
    fn points(p: &[(f64, f64)]) -> Doc {
        Doc::List(p.iter().map(|p| Doc::floats(&[p.0, p.1])).collect())
    }
}

/// The keys of a world file, of each object type, of every object, and of a motion.
const TOP_KEYS: &[&str] = &["base_map", "home", "interior_point", "name", "objects"];
const KINDS: &[(&str, &[&str])] = &[
    ("circle", &["center", "radius"]),
    ("person", &["mode", "radius", "speed", "start_offset", "waypoints"]),
    ("polygon", &["points"]),
    ("rectangle", &["center", "size", "yaw"]),
    ("wall", &["points", "thickness"]),
];
const COMMON_KEYS: &[&str] = &["modeled", "motion", "name", "type"];
const MOTION_KEYS: &[&str] = &["mode", "speed", "start_offset", "waypoints"];

/// A list of names as Python writes it: `['a', 'b']`.
fn names(n: &[&str]) -> String {
    Doc::List(n.iter().map(|s| Doc::Str(s.to_string())).collect()).repr()
}

/// Where in a world document a value is: the object (index and type) or the world itself.
#[derive(Clone, Copy)]
struct At {
    object: Option<usize>,
    kind: Option<&'static str>,
}

impl At {
    fn err(&self, field: &str, why: impl Into<String>) -> Error {
        Error::World {
            object: self.object,
            kind: self.kind,
            field: field.into(),
            reason: why.into(),
        }
    }

    fn number(&self, field: &str, v: &Doc) -> Result<f64> {
        match v {
            Doc::Int(i) => Ok(*i as f64),
            Doc::Float(x) => Ok(*x),
            other => Err(self.err(field, format!("expected a number, got {}", other.repr()))),
        }
    }

    fn point<const N: usize>(&self, field: &str, v: &Doc) -> Result<[f64; N]> {
        match v {
            Doc::List(xs) if xs.len() == N => {
                let mut out = [0.0; N];
                for (o, x) in out.iter_mut().zip(xs) {
                    *o = self.number(field, x)?;
                }
                Ok(out)
            }
            other => {
                Err(self
                    .err(field, format!("expected a list of {N} numbers, got {}", other.repr())))
            }
        }
    }

    fn points(&self, field: &str, v: &Doc) -> Result<Vec<(f64, f64)>> {
        let Doc::List(ps) = v else {
            return Err(
                self.err(field, format!("expected a list of [x, y] points, got {}", v.repr()))
            );
        };
        ps.iter()
            .enumerate()
            .map(|(i, p)| self.point::<2>(&format!("{field}[{i}]"), p).map(|[x, y]| (x, y)))
            .collect()
    }

    fn required<'a>(&self, d: &'a Doc, key: &str) -> Result<&'a Doc> {
        d.get(key).ok_or_else(|| self.err(key, "is required"))
    }

    /// The motion of a mapping with the motion keys, its errors named `motion.<key>`.
    fn motion(&self, m: &Doc) -> Result<Motion> {
        let Doc::Map(items) = m else {
            return Err(self.err("motion", format!("expected a mapping, got {}", m.repr())));
        };
        if let Some(k) = first_unknown(items, MOTION_KEYS) {
            return Err(self.err(
                &format!("motion.{k}"),
                format!("unknown key; expected {}", names(MOTION_KEYS)),
            ));
        }
        let waypoints =
            m.get("waypoints").ok_or_else(|| self.err("motion.waypoints", "is required"))?;
        let speed = m.get("speed").ok_or_else(|| self.err("motion.speed", "is required"))?;
        let mode = match m.get("mode") {
            None => Some(MotionMode::BackAndForth),
            Some(Doc::Str(s)) => MotionMode::from_name(s),
            Some(_) => None,
        };
        let Some(mode) = mode else {
            let got = m.get("mode").map_or(String::new(), Doc::repr);
            let modes = names(&MotionMode::names());
            return Err(self.err("motion.mode", format!("expected one of {modes}, got {got}")));
        };
        Ok(Motion {
            waypoints: self.points("motion.waypoints", waypoints)?,
            speed: self.number("motion.speed", speed)?,
            mode,
            start_offset: match m.get("start_offset") {
                Some(v) => self.number("motion.start_offset", v)?,
                None => 0.0,
            },
        })
    }
}

/// The first key of `items` (in name order) that is not in `allowed`.
fn first_unknown<'a>(items: &'a [(String, Doc)], allowed: &[&str]) -> Option<&'a str> {
    items.iter().map(|(k, _)| k.as_str()).filter(|k| !allowed.contains(k)).min()
}

impl Object {
    /// Object `index` of a world document: a mapping with `type` (`rectangle` with `center`,
    /// `size` and `yaw` (default 0); `circle` with `center` and `radius`; `polygon` with
    /// `points`; `wall` with `points` and `thickness`; `person`, a walking unmodeled circle:
    /// `waypoints`, `speed` (default 1 m/s), `mode`, `start_offset`, `radius` (default 0.2 m)),
    /// `modeled` (default true, false for a person), `motion` (a mapping with `waypoints`,
    /// `speed`, `mode` `back-and-forth` (default) or `loop`, `start_offset` (default 0)) and
    /// `name` (ignored). A moving circle or rectangle may leave `center` out: it is then the
    /// first waypoint. Lengths in metres, angles in radians. Checked with
    /// [`Object::validate`].
    pub fn from_doc(index: usize, d: &Doc) -> Result<Object> {
        let mut at = At { object: Some(index), kind: None };
        let Doc::Map(items) = d else {
            return Err(at.err("type", format!("an object must be a mapping, got {}", d.repr())));
        };
        let kinds: Vec<&str> = KINDS.iter().map(|k| k.0).collect();
        let found = match d.get("type") {
            Some(Doc::Str(t)) => KINDS.iter().find(|k| k.0 == t),
            _ => None,
        };
        let Some(&(kind, keys)) = found else {
            let got = d.get("type").map_or("None".to_string(), Doc::repr);
            return Err(at.err("type", format!("expected one of {}, got {got}", names(&kinds))));
        };
        at.kind = Some(kind);
        let mut allowed: Vec<&str> = keys.iter().chain(COMMON_KEYS).copied().collect();
        allowed.sort_unstable();
        if let Some(k) = first_unknown(items, &allowed) {
            return Err(
                at.err(k, format!("unknown key for a {kind}; expected {}", names(&allowed)))
            );
        }
        let modeled = match d.get("modeled") {
            None => kind != "person",
            Some(Doc::Bool(b)) => *b,
            Some(other) => {
                return Err(
                    at.err("modeled", format!("expected true or false, got {}", other.repr()))
                )
            }
        };
        if kind == "person" {
            if d.get("motion").is_some() {
                return Err(at.err("motion", "a person takes waypoints, speed and mode directly"));
            }
            let mut m: Vec<(String, Doc)> = vec![
                ("waypoints".into(), at.required(d, "waypoints")?.clone()),
                ("speed".into(), d.get("speed").cloned().unwrap_or(Doc::Float(1.0))),
            ];
            for k in ["mode", "start_offset"] {
                if let Some(v) = d.get(k) {
                    m.push((k.into(), v.clone()));
                }
            }
            let motion = at.motion(&Doc::Map(m))?;
            let radius = match d.get("radius") {
                Some(v) => at.number("radius", v)?,
                None => 0.2,
            };
            let center = motion.waypoints.first().copied().unwrap_or((0.0, 0.0));
            let shape = Shape::Circle { center, radius };
            return Ok(Object { shape, modeled, motion: Some(motion) });
        }
        let motion = d.given("motion").map(|m| at.motion(m)).transpose()?;
        let center = || match (d.get("center"), &motion) {
            (Some(c), _) => at.point::<2>("center", c).map(|[x, y]| (x, y)),
            // Too few waypoints are the motion's error (`Object::validate`).
            (None, Some(m)) => Ok(m.waypoints.first().copied().unwrap_or((0.0, 0.0))),
            (None, None) => Err(at.err("center", "is required")),
        };
        let shape = match kind {
            "rectangle" => {
                let center = center()?;
                let [w, h] = at.point::<2>("size", at.required(d, "size")?)?;
                let yaw = d.get("yaw").map_or(Ok(0.0), |v| at.number("yaw", v))?;
                Shape::Rectangle { center, size: (w, h), yaw }
            }
            "circle" => {
                let center = center()?;
                Shape::Circle { center, radius: at.number("radius", at.required(d, "radius")?)? }
            }
            "polygon" => Shape::Polygon { points: at.points("points", at.required(d, "points")?)? },
            _ => {
                let points = at.required(d, "points")?;
                let thickness = at.required(d, "thickness")?;
                Shape::Wall {
                    points: at.points("points", points)?,
                    thickness: at.number("thickness", thickness)?,
                }
            }
        };
        Ok(Object { shape, modeled, motion })
    }

    /// The object as a world document's mapping (what [`Object::from_doc`] reads back).
    pub fn to_doc(&self) -> Doc {
        let mut m: Vec<(String, Doc)> = vec![("type".into(), Doc::Str(self.shape.kind().into()))];
        let mut put = |k: &str, v: Doc| m.push((k.into(), v));
        match &self.shape {
            Shape::Rectangle { center, size, yaw } => {
                put("center", Doc::floats(&[center.0, center.1]));
                put("size", Doc::floats(&[size.0, size.1]));
                put("yaw", Doc::Float(*yaw));
            }
            Shape::Circle { center, radius } => {
                put("center", Doc::floats(&[center.0, center.1]));
                put("radius", Doc::Float(*radius));
            }
            Shape::Polygon { points } => put("points", Doc::points(points)),
            Shape::Wall { points, thickness } => {
                put("points", Doc::points(points));
                put("thickness", Doc::Float(*thickness));
            }
        }
        put("modeled", Doc::Bool(self.modeled));
        let motion = self.motion.as_ref().map_or(Doc::Null, |mo| {
            Doc::Map(vec![
                ("waypoints".into(), Doc::points(&mo.waypoints)),
                ("speed".into(), Doc::Float(mo.speed)),
                ("mode".into(), Doc::Str(mo.mode.name().into())),
                ("start_offset".into(), Doc::Float(mo.start_offset)),
            ])
        });
        put("motion", motion);
        Doc::Map(m)
    }
}

/// A world file's content, checked: what [`World::new`](super::World::new) and
/// [`World::from_grid`](super::World::from_grid) build from, once the caller has read the base
/// map.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldSpec {
    /// `name`, if given (a non-empty string; readers default it to the file's stem).
    pub name: Option<String>,
    /// `base_map`, the path as written (relative to the world file): a map_server map whose
    /// occupied cells become exact, modeled squares.
    pub base_map: Option<String>,
    /// `interior_point` `[x, y]` [m]: a free point of the driven area (free cells not connected
    /// to it are unknown in the localizer's map).
    pub interior_point: Option<(f64, f64)>,
    /// `home` `[x, y, yaw]`: the pose of the `static` path.
    pub home: Option<Pose2>,
    /// `objects`, in index order ([`Object::from_doc`]), each checked ([`Object::validate`]).
    pub objects: Vec<Object>,
}

impl WorldSpec {
    /// A world document (a mapping of `name`, `base_map`, `interior_point`, `home`, `objects`)
    /// checked: every key and value, and every object's geometry.
    pub fn from_doc(doc: &Doc) -> Result<WorldSpec> {
        let at = At { object: None, kind: None };
        let Doc::Map(items) = doc else {
            let what = match doc {
                Doc::List(_) => "list",
                Doc::Str(_) => "str",
                Doc::Null => "NoneType",
                _ => "value",
            };
            return Err(at.err("(top level)", format!("expected a mapping, got {what}")));
        };
        if let Some(k) = first_unknown(items, TOP_KEYS) {
            return Err(at.err(k, format!("unknown key; expected {}", names(TOP_KEYS))));
        }
        let objects = match doc.given("objects") {
            None => &[][..],
            Some(Doc::List(v)) => v.as_slice(),
            Some(other) => {
                return Err(at.err("objects", format!("expected a list, got {}", other.repr())))
            }
        };
        let name = match doc.get("name") {
            None => None,
            Some(Doc::Str(s)) if !s.is_empty() => Some(s.clone()),
            Some(other) => {
                let got = other.repr();
                return Err(at.err("name", format!("expected a non-empty string, got {got}")));
            }
        };
        let base_map = match doc.given("base_map") {
            None => None,
            Some(Doc::Str(s)) => Some(s.clone()),
            Some(other) => {
                return Err(
                    at.err("base_map", format!("expected a file path, got {}", other.repr()))
                )
            }
        };
        if objects.is_empty() && base_map.is_none() {
            return Err(at.err("objects", "a world needs objects or a base_map"));
        }
        let objects = objects
            .iter()
            .enumerate()
            .map(|(i, o)| Object::from_doc(i, o).and_then(|o| o.validate(i).map(|_| o)))
            .collect::<Result<Vec<_>>>()?;
        let interior_point =
            doc.given("interior_point").map(|p| at.point::<2>("interior_point", p)).transpose()?;
        let home = doc.given("home").map(|p| at.point::<3>("home", p)).transpose()?;
        let spec = WorldSpec {
            name,
            base_map,
            interior_point: interior_point.map(|[x, y]| (x, y)),
            home: home.map(|[x, y, yaw]| Pose2::new(x, y, yaw)),
            objects,
        };
        super::world::check_interior_point(spec.interior_point)?;
        super::world::check_home(spec.home)?;
        Ok(spec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(items: &[(&str, Doc)]) -> Doc {
        Doc::Map(items.iter().map(|(k, v)| (k.to_string(), v.clone())).collect())
    }
    fn pts(p: &[(f64, f64)]) -> Doc {
        Doc::points(p)
    }
    fn message(d: &Doc) -> String {
        Object::from_doc(1, d).and_then(|o| o.validate(1)).unwrap_err().to_string()
    }

    #[test]
    fn objects_read_back_what_they_write() {
        let person = map(&[
            ("type", Doc::Str("person".into())),
            ("waypoints", pts(&[(2.0, 2.0), (8.0, 2.0)])),
            ("speed", Doc::Int(1)),
        ]);
        let o = Object::from_doc(0, &person).unwrap();
        assert!(!o.modeled && o.motion.as_ref().unwrap().speed == 1.0);
        assert_eq!(o.shape, Shape::Circle { center: (2.0, 2.0), radius: 0.2 });
        assert_eq!(Object::from_doc(0, &o.to_doc()).unwrap(), o);
        let wall = map(&[
            ("type", Doc::Str("wall".into())),
            ("points", pts(&[(0.0, 0.0), (1.0, 0.0)])),
            ("thickness", Doc::Float(0.1)),
        ]);
        let w = Object::from_doc(3, &wall).unwrap();
        assert!(w.modeled && w.motion.is_none());
        assert_eq!(Object::from_doc(3, &w.to_doc()).unwrap(), w);
    }

    #[test]
    fn errors_name_the_object_its_type_and_the_field() {
        let circle = |extra: &[(&str, Doc)]| {
            let mut items =
                vec![("type", Doc::Str("circle".into())), ("center", Doc::floats(&[0.0, 0.0]))];
            items.extend(extra.iter().cloned());
            map(&items)
        };
        let m = message(&circle(&[]));
        assert!(m.contains("object 1 (circle): field `radius`: is required"), "{m}");
        let m = message(&circle(&[("radius", Doc::Int(-1))]));
        assert!(m.contains("field `radius`: must be > 0"), "{m}");
        let m = message(&circle(&[("radius", Doc::Int(1)), ("colour", Doc::Str("red".into()))]));
        assert!(m.contains("`colour`: unknown key for a circle"), "{m}");
        let m = message(&map(&[("type", Doc::Str("box".into()))]));
        assert!(m.contains("object 1: field `type`: expected one of ['circle',"), "{m}");
        let motion = map(&[("waypoints", pts(&[(0.0, 0.0)])), ("speed", Doc::Int(1))]);
        let m = message(&circle(&[("radius", Doc::Int(1)), ("motion", motion)]));
        assert!(m.contains("`motion.waypoints`: needs at least 2"), "{m}");
        let poly = map(&[("type", Doc::Str("polygon".into())), ("points", pts(&[(0.0, 0.0)]))]);
        assert!(message(&poly).contains("`points`: needs at least 3"));
        let bad_point = map(&[
            ("type", Doc::Str("polygon".into())),
            ("points", Doc::List(vec![Doc::floats(&[0.0])])),
        ]);
        assert!(message(&bad_point).contains("field `points[0]`: expected a list of 2 numbers"));
    }

    #[test]
    fn a_world_document_is_checked_whole() {
        let o = map(&[
            ("type", Doc::Str("circle".into())),
            ("center", Doc::floats(&[1.0, 1.0])),
            ("radius", Doc::Float(0.5)),
        ]);
        let doc = map(&[
            ("name", Doc::Str("room".into())),
            ("home", Doc::floats(&[1.0, 2.0, 0.5])),
            ("objects", Doc::List(vec![o])),
        ]);
        let spec = WorldSpec::from_doc(&doc).unwrap();
        assert_eq!((spec.name.as_deref(), spec.objects.len()), (Some("room"), 1));
        assert_eq!(spec.home, Some(Pose2::new(1.0, 2.0, 0.5)));
        let err = |d: &Doc| WorldSpec::from_doc(d).unwrap_err().to_string();
        assert!(err(&map(&[("objets", Doc::List(vec![]))])).contains("`objets`: unknown key"));
        assert!(err(&map(&[])).contains("a world needs objects or a base_map"));
        assert!(err(&Doc::List(vec![])).contains("expected a mapping, got list"));
    }
}
