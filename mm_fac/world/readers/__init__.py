"""Readers of field maps: survey DEMs (GeoTIFF), lidar clouds (LAS/LAZ), ETH grid_map bags.

Each reader returns a :class:`Raster` (plain arrays; NaN = unknown cell). The heavy libraries
(rasterio, laspy, rosbags: the ``maps`` extra) are imported only when a reader runs; without
them the reader raises :class:`mm_fac.errors.MissingExtraError`.
"""

from mm_fac.world.readers.geotiff import read_geotiff
from mm_fac.world.readers.grid_map import read_grid_map
from mm_fac.world.readers.point_cloud import read_point_cloud
from mm_fac.world.readers.raster import MapFileError, Raster

__all__ = ["MapFileError", "Raster", "read_geotiff", "read_grid_map", "read_point_cloud"]
