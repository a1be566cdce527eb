# Type stubs of the compiled extension `sievemcl._core` (checked with `python -m mypy.stubtest`).
# One section per binding module. PyO3 shows non-literal defaults as `...`; a pyclass is
# @final unless declared with `subclass`, and then a @disjoint_base (PEP 800).

import os
from collections.abc import Sequence
from typing import final

import numpy as np
import numpy.typing as npt
from typing_extensions import disjoint_base

__version__: str

# --- map -----------------------------------------------------------------------------------

@disjoint_base
class OccupancyGrid:
    def __new__(
        cls,
        data: npt.ArrayLike,
        resolution: float,
        origin: tuple[float, float, float] = ...,
    ) -> OccupancyGrid: ...
    @property
    def data(self) -> npt.NDArray[np.int8]: ...
    @property
    def resolution(self) -> float: ...
    @property
    def origin(self) -> tuple[float, float, float]: ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    def class_counts(self) -> tuple[int, int, int]: ...
    def world_to_cell(self, x: float, y: float) -> tuple[int, int]: ...
    def cell_to_world(self, col: int, row: int) -> tuple[float, float]: ...

# --- sensor --------------------------------------------------------------------------------

@final
class LaserScan:
    def __new__(
        cls,
        ranges: npt.ArrayLike,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        base_from_laser: tuple[float, float, float] = ...,
    ) -> LaserScan: ...
    @property
    def ranges(self) -> npt.NDArray[np.float32]: ...
    @property
    def angle_min(self) -> float: ...
    @property
    def angle_increment(self) -> float: ...
    @property
    def range_min(self) -> float: ...
    @property
    def range_max(self) -> float: ...
    @property
    def base_from_laser(self) -> tuple[float, float, float]: ...
    @property
    def angles(self) -> npt.NDArray[np.float64]: ...
    @property
    def valid(self) -> npt.NDArray[np.bool_]: ...
    @property
    def max_range(self) -> npt.NDArray[np.bool_]: ...
    def __len__(self) -> int: ...

@final
class BeamModel:
    def __new__(
        cls,
        z_hit: float = 0.8,
        z_short: float = 0.1,
        z_max: float = 0.05,
        z_rand: float = 0.05,
        sigma_hit: float = 0.2,
        lambda_short: float = 0.1,
        combine: str = "product",
        temper: float = 1.0,
        exact_normaliser: bool = False,
    ) -> BeamModel: ...
    @property
    def z_hit(self) -> float: ...
    @property
    def z_short(self) -> float: ...
    @property
    def z_max(self) -> float: ...
    @property
    def z_rand(self) -> float: ...
    @property
    def sigma_hit(self) -> float: ...
    @property
    def lambda_short(self) -> float: ...
    @property
    def combine(self) -> str: ...
    @property
    def temper(self) -> float: ...
    def params(self) -> dict[str, float]: ...
    def beam_likelihoods(
        self,
        grid: OccupancyGrid,
        pose: tuple[float, float, float],
        scan: LaserScan,
        raycaster: str | RayCaster | None = None,
    ) -> npt.NDArray[np.float64]: ...
    def log_likelihood(
        self,
        grid: OccupancyGrid,
        poses: npt.ArrayLike,
        scan: LaserScan,
        select: str | Sequence[int] | npt.NDArray[np.integer] | None = None,
        d: float = 0.7,
        max_beams: int = 30,
        weights: npt.NDArray[np.float64] | None = None,
        gamma: float = 0.99,
        raycaster: str | RayCaster | None = None,
    ) -> npt.NDArray[np.float64]: ...
    def log_likelihood_with_rays(
        self,
        grid: OccupancyGrid,
        poses: npt.ArrayLike,
        scan: LaserScan,
        select: str | Sequence[int] | npt.NDArray[np.integer] | None = None,
        d: float = 0.7,
        max_beams: int = 30,
        weights: npt.NDArray[np.float64] | None = None,
        gamma: float = 0.99,
        raycaster: str | RayCaster | None = None,
    ) -> tuple[npt.NDArray[np.float64], int]: ...

@final
class LikelihoodFieldModel:
    def __new__(
        cls,
        z_hit: float = 0.5,
        z_rand: float = 0.5,
        sigma_hit: float = 0.2,
        max_dist: float = 2.0,
        combine: str = "product",
        temper: float = 1.0,
        unknown_is_obstacle: bool = False,
        normalize_gaussian: bool = False,
    ) -> LikelihoodFieldModel: ...
    @property
    def z_hit(self) -> float: ...
    @property
    def z_rand(self) -> float: ...
    @property
    def sigma_hit(self) -> float: ...
    @property
    def max_dist(self) -> float: ...
    @property
    def combine(self) -> str: ...
    @property
    def temper(self) -> float: ...
    def beam_likelihoods(
        self,
        grid: OccupancyGrid,
        pose: tuple[float, float, float],
        scan: LaserScan,
        raycaster: str | RayCaster | None = None,
    ) -> npt.NDArray[np.float64]: ...
    def log_likelihood(
        self,
        grid: OccupancyGrid,
        poses: npt.ArrayLike,
        scan: LaserScan,
        select: str | Sequence[int] | npt.NDArray[np.integer] | None = None,
        d: float = 0.7,
        max_beams: int = 30,
        weights: npt.NDArray[np.float64] | None = None,
        gamma: float = 0.99,
        raycaster: str | RayCaster | None = None,
    ) -> npt.NDArray[np.float64]: ...
    def log_likelihood_with_rays(
        self,
        grid: OccupancyGrid,
        poses: npt.ArrayLike,
        scan: LaserScan,
        select: str | Sequence[int] | npt.NDArray[np.integer] | None = None,
        d: float = 0.7,
        max_beams: int = 30,
        weights: npt.NDArray[np.float64] | None = None,
        gamma: float = 0.99,
        raycaster: str | RayCaster | None = None,
    ) -> tuple[npt.NDArray[np.float64], int]: ...

@final
class LikelihoodFieldProbModel:
    def __new__(
        cls,
        z_hit: float = 0.5,
        z_rand: float = 0.5,
        sigma_hit: float = 0.2,
        max_dist: float = 2.0,
        do_beamskip: bool = False,
        beam_skip_distance: float = 0.5,
        beam_skip_threshold: float = 0.3,
        beam_skip_error_threshold: float = 0.9,
        unknown_is_obstacle: bool = False,
        normalize_gaussian: bool = False,
    ) -> LikelihoodFieldProbModel: ...
    @property
    def z_hit(self) -> float: ...
    @property
    def z_rand(self) -> float: ...
    @property
    def sigma_hit(self) -> float: ...
    @property
    def max_dist(self) -> float: ...
    @property
    def do_beamskip(self) -> bool: ...
    @property
    def beam_skip_distance(self) -> float: ...
    @property
    def beam_skip_threshold(self) -> float: ...
    @property
    def beam_skip_error_threshold(self) -> float: ...
    def beam_likelihoods(
        self,
        grid: OccupancyGrid,
        pose: tuple[float, float, float],
        scan: LaserScan,
        raycaster: str | RayCaster | None = None,
    ) -> npt.NDArray[np.float64]: ...
    def integrated_beams(
        self,
        grid: OccupancyGrid,
        poses: npt.ArrayLike,
        scan: LaserScan,
        select: str | Sequence[int] | npt.NDArray[np.integer] | None = None,
        d: float = 0.7,
        max_beams: int = 30,
        converged: bool = True,
    ) -> npt.NDArray[np.int64]: ...
    def log_likelihood(
        self,
        grid: OccupancyGrid,
        poses: npt.ArrayLike,
        scan: LaserScan,
        select: str | Sequence[int] | npt.NDArray[np.integer] | None = None,
        d: float = 0.7,
        max_beams: int = 30,
        weights: npt.NDArray[np.float64] | None = None,
        gamma: float = 0.99,
        raycaster: str | RayCaster | None = None,
        converged: bool = True,
    ) -> npt.NDArray[np.float64]: ...

def select_beams(
    scan: LaserScan,
    method: str = "sieve",
    d: float = 0.7,
    max_beams: int = 30,
    keep_max_range: bool = False,
) -> npt.NDArray[np.int64]: ...
def learn_beam_model(
    grid: OccupancyGrid,
    scans: Sequence[LaserScan],
    poses: npt.ArrayLike,
    raycaster: str | RayCaster | None = None,
    max_iterations: int = 500,
    tolerance: float = 1e-07,
) -> BeamModel: ...
def peak_ratio(
    grid: OccupancyGrid,
    scans: Sequence[LaserScan],
    poses: npt.ArrayLike,
    d: float | Sequence[float] | None = None,
    model: BeamModel | LikelihoodFieldModel | LikelihoodFieldProbModel | None = None,
    min_separation: float = 0.0,
    raycaster: str | RayCaster | None = None,
) -> dict[str, npt.NDArray[np.float64] | npt.NDArray[np.int64]]: ...

# --- raycast -------------------------------------------------------------------------------

@final
class RayCaster:
    def __new__(
        cls,
        grid: OccupancyGrid,
        method: str = "bresenham",
        *,
        max_range: float,
        unknown_is_obstacle: bool = True,
        off_map_is_obstacle: bool = True,
        theta_bins: int = 360,
        memory_budget_mb: float = 512.0,
    ) -> RayCaster: ...
    def cast(self, poses: npt.ArrayLike, angles: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    @property
    def rays_cast(self) -> int: ...
    @property
    def method(self) -> str: ...
    @property
    def max_range(self) -> float: ...
    @property
    def unknown_is_obstacle(self) -> bool: ...
    @property
    def off_map_is_obstacle(self) -> bool: ...
    @property
    def theta_bins(self) -> int: ...

# --- filter --------------------------------------------------------------------------------

@final
class Config:
    """The validated filter configuration (nav2_amcl parameter names; ROS 1 names accepted)."""

    def __new__(cls, **fields: bool | int | float | str) -> Config: ...
    @staticmethod
    def from_pairs(pairs: Sequence[tuple[str, object]], source: str | None = None) -> Config: ...
    @staticmethod
    def from_yaml(path: str | os.PathLike[str]) -> Config: ...
    def replace(self, **fields: bool | int | float | str) -> Config: ...
    def to_dict(self) -> dict[str, bool | int | float | str]: ...
    @property
    def unknown_keys(self) -> list[str]: ...
    @property
    def ignored_keys(self) -> list[str]: ...
    @property
    def source(self) -> str | None: ...
    def __getattr__(self, name: str) -> bool | int | float | str: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Estimate:
    @property
    def pose(self) -> tuple[float, float, float]: ...
    @property
    def covariance(self) -> npt.NDArray[np.float64]: ...
    @property
    def mean(self) -> tuple[float, float, float]: ...
    @property
    def updated(self) -> bool: ...
    @property
    def resampled(self) -> bool: ...
    @property
    def uniform_fallback(self) -> bool: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def converged(self) -> bool: ...
    @property
    def ess(self) -> float: ...
    @property
    def rays_cast(self) -> int: ...
    @property
    def beams_used(self) -> int: ...
    @property
    def injected(self) -> int: ...
    @property
    def n_clusters(self) -> int: ...
    @property
    def cluster_weight(self) -> float: ...
    @property
    def kld_bins(self) -> int: ...
    @property
    def fit(self) -> float: ...

@final
class Localizer:
    def __new__(cls, grid: OccupancyGrid, config: Config | None = None) -> Localizer: ...
    def init_pose(self, pose: tuple[float, float, float], cov: npt.ArrayLike) -> None: ...
    def init_global(self) -> None: ...
    def force_update(self) -> None: ...
    def update(self, odom_pose: tuple[float, float, float], scan: LaserScan) -> Estimate: ...
    @property
    def estimate(self) -> Estimate: ...
    @property
    def particles(self) -> npt.NDArray[np.float64]: ...
    @property
    def weights(self) -> npt.NDArray[np.float64]: ...
    @property
    def rays_cast(self) -> int: ...
    @property
    def n_particles(self) -> int: ...
    @property
    def config(self) -> Config: ...

def kld_sample_bound(bins: int, err: float, z: float) -> int: ...

# --- sim -----------------------------------------------------------------------------------

@final
class SimWorld:
    def __new__(
        cls,
        name: str,
        objects: list[dict[str, object]],
        base_map: OccupancyGrid | None = None,
        interior_point: tuple[float, float] | None = None,
        home: tuple[float, float, float] | None = None,
    ) -> SimWorld: ...
    @staticmethod
    def builtin(name: str) -> SimWorld: ...
    @staticmethod
    def builtin_names() -> list[str]: ...
    @property
    def name(self) -> str: ...
    def objects(self) -> list[dict[str, object]]: ...
    @property
    def interior_point(self) -> tuple[float, float] | None: ...
    @property
    def home(self) -> tuple[float, float, float] | None: ...
    @property
    def base_map(self) -> OccupancyGrid | None: ...
    def rasterize(self, resolution: float) -> OccupancyGrid: ...
    def cast(
        self,
        x: npt.NDArray[np.float64],
        y: npt.NDArray[np.float64],
        theta: npt.NDArray[np.float64],
        max_range: float,
        t: float = 0.0,
    ) -> npt.NDArray[np.float64]: ...
    def object_positions(self, t: float = 0.0) -> npt.NDArray[np.float64]: ...

@final
class SimPath:
    @staticmethod
    def builtin(name: str, world: SimWorld) -> SimPath: ...
    @staticmethod
    def builtin_names() -> list[str]: ...
    @staticmethod
    def waypoints(points: npt.ArrayLike, mode: str = "once") -> SimPath: ...
    @staticmethod
    def stationary(pose: tuple[float, float, float]) -> SimPath: ...
    @property
    def points(self) -> npt.NDArray[np.float64]: ...
    @property
    def mode(self) -> str: ...
    @property
    def start_pose(self) -> tuple[float, float, float]: ...
    @property
    def length(self) -> float: ...
    def distance_to(self, xy: npt.ArrayLike) -> npt.NDArray[np.float64]: ...

@final
class SimLog:
    @property
    def times(self) -> npt.NDArray[np.float64]: ...
    @property
    def true_poses(self) -> npt.NDArray[np.float64]: ...
    @property
    def odom_poses(self) -> npt.NDArray[np.float64]: ...
    @property
    def ranges(self) -> npt.NDArray[np.float32]: ...
    @property
    def odom_times(self) -> npt.NDArray[np.float64]: ...
    @property
    def odom_stream(self) -> npt.NDArray[np.float64]: ...
    @property
    def true_stream(self) -> npt.NDArray[np.float64]: ...
    @property
    def object_positions(self) -> npt.NDArray[np.float64]: ...
    @property
    def map(self) -> OccupancyGrid: ...
    @property
    def angle_min(self) -> float: ...
    @property
    def angle_increment(self) -> float: ...
    @property
    def range_min(self) -> float: ...
    @property
    def range_max(self) -> float: ...
    @property
    def base_from_laser(self) -> tuple[float, float, float]: ...
    def scan(self, i: int) -> LaserScan: ...
    def __len__(self) -> int: ...

def simulate(
    world: SimWorld,
    path: SimPath,
    duration: float,
    seed: int = 0,
    *,
    speed: float = 1.0,
    max_angular_speed: float = 1.5,
    lookahead: float = 0.4,
    control_rate: float = 100.0,
    odom_rate: float = 10.0,
    scan_rate: float = 10.0,
    odom_alphas: tuple[float, float, float, float] = ...,
    robot_radius: float = 0.2,
    map_resolution: float = 0.05,
    laser_fov: float = ...,
    laser_beams: int = 181,
    laser_range_min: float = 0.0,
    laser_range_max: float = 8.0,
    base_from_laser: tuple[float, float, float] = ...,
    laser_sigma: float = 0.01,
    laser_p_dropout: float = 0.0,
    laser_p_short: float = 0.0,
    laser_lambda_short: float = 0.1,
    kidnap_time: float | None = None,
    kidnap_pose: tuple[float, float, float] | None = None,
) -> SimLog: ...
def map_from_log(
    log: SimLog,
    seed: int,
    translation_error: float,
    rotation_error: float,
    correlation_length: float,
    jitter_translation: float,
    jitter_rotation: float,
    occupied_threshold: float,
    max_range_free: float,
) -> OccupancyGrid: ...
