//! Configuration keys shared by several observation models: one descriptor each, so that the
//! models that own them agree on names, units and valid values (their defaults may differ: each
//! model's parameter struct has its own).

use crate::config::Key;

/// Weight of the hit component. ROS 1 `laser_z_hit` (0.95).
pub(crate) const Z_HIT: Key = weight_key("z_hit", &["laser_z_hit"], "0.95");
/// Weight of the short-reading component. ROS 1 `laser_z_short` (0.1).
pub(crate) const Z_SHORT: Key = weight_key("z_short", &["laser_z_short"], "0.1");
/// Weight of the max-range component. ROS 1 `laser_z_max` (0.05).
pub(crate) const Z_MAX: Key = weight_key("z_max", &["laser_z_max"], "0.05");
/// Weight of the random-reading component. ROS 1 `laser_z_rand` (0.05).
pub(crate) const Z_RAND: Key = weight_key("z_rand", &["laser_z_rand"], "0.05");

/// The key of a mixture weight `name`, in [0, 1]: also spelt as its ROS 1 name (`ros1[0]`),
/// where its default is `ros1_default`.
const fn weight_key(
    name: &'static str,
    ros1: &'static [&'static str],
    ros1_default: &'static str,
) -> Key {
    Key::new(name).aliases(ros1).ros1_named(ros1[0], ros1_default).closed(0.0, 1.0)
}
/// Std-dev of the hit Gaussian [m]. ROS 1 `laser_sigma_hit` (0.2).
pub(crate) const SIGMA_HIT: Key = Key::new("sigma_hit")
    .aliases(&["laser_sigma_hit"])
    .ros1_named("laser_sigma_hit", "0.2")
    .unit("m")
    .above(0.0);
