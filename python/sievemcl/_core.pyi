# Type stubs of the compiled extension `sievemcl._core` (checked with `python -m mypy.stubtest`).
# One section per binding module. PyO3 shows non-literal defaults as `...`; a pyclass is
# @final unless declared with `subclass`, and then a @disjoint_base (PEP 800).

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
        data: npt.NDArray[np.int8],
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

# --- raycast -------------------------------------------------------------------------------

# --- filter --------------------------------------------------------------------------------

# --- sim -----------------------------------------------------------------------------------
