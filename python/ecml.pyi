"""Type stubs of the ecml module; help(ecml) and help(ecml.Localizer) hold the documentation."""
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

class Localization:
    heatmap: Optional[npt.NDArray[np.float32]]
    @property
    def hypotheses(self) -> List[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def __getattr__(self, name: str) -> Any: ...

class Map:
    @staticmethod
    def open(path: str, mpp: float = 1.83, source_mpp: Optional[float] = None) -> "Map": ...
    @staticmethod
    def from_array(
        rgb: npt.ArrayLike,
        mpp: Optional[float] = None,
        geotransform: Optional[Sequence[float]] = None,
        crs: str = "",
        working_mpp: float = 1.83,
    ) -> "Map": ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def mpp(self) -> float: ...
    @property
    def crs(self) -> str: ...
    @property
    def georeferenced(self) -> bool: ...
    @property
    def rgb(self) -> npt.NDArray[np.float32]: ...
    def pixel_to_crs(self, x: float, y: float) -> Tuple[float, float]: ...
    def crs_to_pixel(self, easting: float, northing: float) -> Tuple[float, float]: ...
    def pixel_to_latlon(self, x: float, y: float) -> Tuple[float, float]: ...
    def latlon_to_pixel(self, lat: float, lon: float) -> Tuple[float, float]: ...
    def pixel_to_source(self, x: float, y: float) -> Tuple[float, float]: ...
    def source_to_pixel(self, x: float, y: float) -> Tuple[float, float]: ...

class Localizer:
    def __init__(
        self,
        models: Union[None, str, Sequence[str]] = None,
        search: str = "default",
        precision: str = "auto",
        threads: int = 0,
    ) -> None: ...
    def localize(
        self,
        points: npt.ArrayLike,
        map: Map,
        heading_deg: Optional[float] = None,
        heading_tolerance_deg: float = 10.0,
        heatmap: bool = True,
    ) -> Localization: ...

class Tracker:
    def __init__(
        self,
        localizer: Localizer,
        map: Map,
        heading_deg: Optional[float] = None,
        heading_tolerance_deg: float = 10.0,
        particles: int = 2000,
        seed: int = 1,
    ) -> None: ...
    def step(
        self,
        points: Optional[npt.ArrayLike],
        odometry: Optional[Tuple[float, float, float]] = None,
    ) -> Localization: ...

def read_scan(path: str) -> npt.NDArray[np.float32]: ...

def render_bev(
    points: npt.ArrayLike, heading_deg: float, size_px: int = 64, mpp: float = 1.83
) -> npt.NDArray[np.float32]: ...
