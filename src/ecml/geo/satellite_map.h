#pragma once
/// SatelliteMap: an RGB image on a north-up metric grid at the working resolution (default
/// 1.83 m/px), with conversions between its pixels, its metric CRS, WGS84 lat/lon and the
/// pixel grid of the source raster it was loaded from.
#include <memory>
#include <optional>
#include <string>

#include "ecml/core/defaults.h"
#include "ecml/core/image.h"
#include "ecml/core/pose.h"
#include "ecml/geo/geo_transform.h"

namespace ecml::geo {

struct MapLoadOptions {
  double mpp = kDefaultMpp;          ///< working resolution, metres per pixel
  std::optional<double> source_mpp;  ///< metres per pixel of a plain image (no CRS; a world
                                     ///< file without CRS is then ignored); unused when georeferenced
  bool progress = true;              ///< show a progress bar while warping large rasters
  /// Most pixels of the working grid (width x height at `mpp`): a larger map is refused before
  /// any memory is allocated for it (12 bytes a pixel; the default 2^27 is 1.5 GB, 21 x 21 km
  /// at 1.83 m/px).
  double max_pixels = double{1 << 27};
};

class SatelliteMap {
 public:
  /// Loads any raster GDAL opens. Georeferenced rasters (CRS from the raster, its .aux.xml or a
  /// .prj beside it) are warped (area average when shrinking, bilinear when enlarging) to a
  /// north-up grid in a metric CRS: their own if projected in metres with ground-true scale
  /// (within 1 %), else the WGS84 UTM zone of their centre (always for Web Mercator: its
  /// nominal metres are 1/cos(lat) ground metres).
  /// Plain images need options.source_mpp. Throws ecml::Error naming the file and the problem.
  /// Colour: bands 1-3 (or the bands tagged red/green/blue), 1 band = grey replicated,
  /// palettes expanded, alpha/nodata/mask pixels become 0. Byte values are divided by 255,
  /// UInt16 by 2^NBITS - 1 (65535 by default); other types are stretched from their 0.1st to
  /// 99.9th percentile onto [0, 1] unless they already lie in [0, 1].
  static SatelliteMap Load(const std::string& path, const MapLoadOptions& options = {});

  /// A map from an image already on a metric grid (simulator, tests). Empty crs_wkt means a
  /// pixel-only map; `transform` maps pixels to that CRS (WKT or "EPSG:NNNN"). Its source grid
  /// is its own (PixelToSource is the identity).
  static SatelliteMap FromImage(Image rgb, double mpp, const GeoTransform& transform,
                                const std::string& crs_wkt);

  /// A raster in memory loaded as Load loads a file (warped onto the working grid at
  /// options.mpp): `rgb` 3 x H x W with values in [0, 1], georeferenced by `transform` and `crs`
  /// (WKT or "EPSG:NNNN"), or a plain image of options.source_mpp metres per pixel (no
  /// transform, `crs` empty). `name` stands for the file in messages. Throws ecml::Error for a
  /// wrong shape, values that are not finite or outside [0, 1], or what Load refuses.
  static SatelliteMap FromRaster(const Image& rgb, const std::optional<GeoTransform>& transform,
                                 const std::string& crs, const MapLoadOptions& options,
                                 const std::string& name = "(array)");

  SatelliteMap();
  ~SatelliteMap();
  SatelliteMap(SatelliteMap&&) noexcept;
  SatelliteMap& operator=(SatelliteMap&&) noexcept;
  SatelliteMap(const SatelliteMap&);
  SatelliteMap& operator=(const SatelliteMap&);

  const Image& rgb() const { return rgb_; }  ///< 3 x H x W, values in [0, 1]
  int width() const { return rgb_.width; }
  int height() const { return rgb_.height; }
  double mpp() const { return mpp_; }
  bool georeferenced() const { return !crs_wkt_.empty(); }
  const std::string& crs_wkt() const { return crs_wkt_; }
  /// "EPSG:26910" when the CRS has an EPSG code, else the WKT.
  std::string crs_name() const;  ///< "" for pixel-only maps
  const GeoTransform& transform() const { return transform_; }
  const std::string& source_path() const { return source_path_; }

  /// Map pixel <-> map CRS; for pixel-only maps a local metric frame (origin top-left, north up).
  EastNorth PixelToCrs(PixelXY p) const;
  PixelXY CrsToPixel(EastNorth en) const;
  LatLon PixelToLatLon(PixelXY p) const;  ///< throws when not georeferenced
  PixelXY LatLonToPixel(LatLon ll) const;  ///< throws when not georeferenced
  /// Working pixel -> pixel of the source raster's own grid (identity for FromImage maps).
  PixelXY PixelToSource(PixelXY p) const;
  PixelXY SourceToPixel(PixelXY p) const;
  /// A position in the CRS of the file the map was loaded from (feet, degrees, another zone)
  /// -> the map's working CRS (identity for maps already in it, plain and FromImage maps).
  EastNorth SourceCrsToCrs(EastNorth en) const;

  /// The d x d tile whose centre is the pixel corner (cx, cy): rows cy-d/2 .. cy-d/2+d-1.
  /// Throws ecml::Error when the tile does not lie inside the map.
  Image Crop(int cx, int cy, int d) const;
  /// The same tile where it may reach past the border: the pixels outside the map take the mean
  /// colour of those inside. Throws ecml::Error when no pixel of it is on the map.
  Image CropPadded(int cx, int cy, int d) const;
  /// True when Crop(cx, cy, d) is inside the map.
  bool TileFits(int cx, int cy, int d) const;
  /// Throws ecml::Error naming the map when it is smaller than one d x d tile.
  void RequireTile(int d) const;

 private:
  struct Projections;  // PROJ/OGR transforms (created once per map, shared by copies)
  Image rgb_;
  double mpp_ = kDefaultMpp;
  GeoTransform transform_;
  std::string crs_wkt_;
  std::string source_path_;
  GeoTransform source_transform_;  // source raster pixel -> source CRS
  std::string source_crs_wkt_;
  bool source_is_identity_ = true;
  double source_scale_ = 1.0;  // plain images: working px = source px / source_scale_
  mutable std::shared_ptr<Projections> proj_;
};

}  // namespace ecml::geo
