#include "ecml/geo/satellite_map.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <mutex>
#include <utility>

#include <cpl_vsi.h>

#include "ecml/core/error.h"
#include "ecml/geo/gdal_handles.h"
#include "ecml/geo/map_raster.h"
#include "ecml/geo/metric_crs.h"

namespace ecml::geo {

/// The coordinate transformations of one map. OGR transforms are not thread-safe: one mutex.
struct SatelliteMap::Projections {
  /// `source_crs_wkt` empty: the source raster is in the map's own CRS.
  Projections(const std::string& crs_wkt, const std::string& source_crs_wkt, const std::string& what)
      : what_(what) {
    const OGRSpatialReference crs = ParseSrs(crs_wkt, what);
    const OGRSpatialReference wgs84 = Wgs84();
    to_wgs84_ = MakeTransform(crs, wgs84, what);
    from_wgs84_ = MakeTransform(wgs84, crs, what);
    if (!source_crs_wkt.empty()) {
      const OGRSpatialReference source = ParseSrs(source_crs_wkt, what);
      if (!source.IsSame(&crs)) {
        to_source_ = MakeTransform(crs, source, what);
        from_source_ = MakeTransform(source, crs, what);
      }
    }
  }
  LatLon ToWgs84(EastNorth en) {
    const auto [x, y] = Apply(*to_wgs84_, en.easting, en.northing, "latitude/longitude");
    return {y, x};
  }
  EastNorth FromWgs84(LatLon ll) {
    const auto [x, y] = Apply(*from_wgs84_, ll.lon, ll.lat, "the map CRS");
    return {x, y};
  }
  EastNorth ToSource(EastNorth en) {
    if (!to_source_) return en;
    const auto [x, y] = Apply(*to_source_, en.easting, en.northing, "the source CRS");
    return {x, y};
  }
  EastNorth FromSource(EastNorth en) {
    if (!from_source_) return en;
    const auto [x, y] = Apply(*from_source_, en.easting, en.northing, "the map CRS");
    return {x, y};
  }

 private:
  std::pair<double, double> Apply(OGRCoordinateTransformation& t, double x, double y, const char* to) {
    std::lock_guard<std::mutex> lock(mutex_);
    const double x0 = x, y0 = y;
    if (!t.Transform(1, &x, &y) || !std::isfinite(x) || !std::isfinite(y))
      Fail(what_, ": cannot convert (", x0, ", ", y0, ") to ", to);
    return {x, y};
  }
  std::string what_;
  std::mutex mutex_;
  TransformPtr to_wgs84_, from_wgs84_, to_source_, from_source_;
};

namespace {

void CheckOptions(const std::string& path, const MapLoadOptions& options) {
  if (!(options.mpp > 0 && std::isfinite(options.mpp)))
    Fail("map ", path, ": working resolution must be a positive number of metres per pixel, got ", options.mpp);
  if (!(options.max_pixels >= 1))
    Fail("map ", path, ": `max_pixels` must be at least 1, got ", options.max_pixels);
  if (options.source_mpp && !(*options.source_mpp > 0 && std::isfinite(*options.source_mpp)))
    Fail("map ", path, ": `source_mpp` must be a positive number of metres per pixel, got ", *options.source_mpp);
}

/// The metric CRS of a georeferenced raster and the CRS its warp targets ("" = its own).
struct Placement {
  std::string crs_wkt;
  std::string warp_crs;
};

Placement PlaceGeoreferenced(GDALDatasetH source, GDALDatasetH vrt, const Georeference& georef,
                             const std::string& what) {
  OGRSpatialReference source_crs = ParseSrs(georef.crs_wkt, what);
  // The CRS may come from a sidecar .prj GDAL does not read, or have lost its vertical part.
  GDALSetSpatialRef(vrt, OGRSpatialReference::ToHandle(&source_crs));
  const EastNorth centre =
      georef.transform->PixelToCrs({0.5 * GDALGetRasterXSize(source), 0.5 * GDALGetRasterYSize(source)});
  const MetricCrs metric = ChooseMetricCrs(source_crs, centre, what);
  if (metric.is_source) return {georef.crs_wkt, ""};
  const std::string wkt = ToWkt(metric.srs);
  return {wkt, wkt};
}

/// Gives a plain image the metric pixel grid of options.source_mpp; returns that resolution.
double PlacePlain(GDALDatasetH vrt, const Georeference& georef, const MapLoadOptions& options,
                  const std::string& path) {
  if (georef.has_gcps_only)
    Fail("map ", path, " is georeferenced by ground control points only; rectify it first "
         "(gdalwarp -t_srs <metric CRS> in out.tif) or pass a plain image with its resolution (`source_mpp`)");
  if (!options.source_mpp) {
    if (georef.transform)
      Fail(path, " has no georeference (a geotransform but no CRS: add a .prj or .aux.xml); "
           "pass its resolution (`source_mpp`, metres per pixel)");
    Fail(path, " has no georeference; pass its resolution (`source_mpp`, metres per pixel)");
  }
  const double s = *options.source_mpp;
  std::array<double, 6> gt{0.0, s, 0.0, 0.0, 0.0, -s};
  GDALSetSpatialRef(vrt, nullptr);
  if (GDALSetGeoTransform(vrt, gt.data()) != CE_None)
    Fail("map ", path, ": cannot set up its pixel grid (", LastGdalError(), ")");
  return s;
}

}  // namespace

SatelliteMap::SatelliteMap() = default;
SatelliteMap::~SatelliteMap() = default;
SatelliteMap::SatelliteMap(SatelliteMap&&) noexcept = default;
SatelliteMap& SatelliteMap::operator=(SatelliteMap&&) noexcept = default;
SatelliteMap::SatelliteMap(const SatelliteMap&) = default;
SatelliteMap& SatelliteMap::operator=(const SatelliteMap&) = default;

SatelliteMap SatelliteMap::Load(const std::string& path, const MapLoadOptions& options) {
  CheckOptions(path, options);
  const std::string what = "map " + path;
  DatasetPtr source = OpenRaster(path);
  QuietGdalErrors quiet;
  RgbRaster rgb = SelectRgbBands(source.get(), path);
  const Georeference georef = ReadGeoreference(source.get(), path);

  SatelliteMap map;
  map.source_path_ = path;
  map.mpp_ = options.mpp;
  map.source_is_identity_ = false;
  std::string warp_crs;  // "" = warp within the source's own CRS (or pixel grid)
  if (georef.transform && !georef.crs_wkt.empty()) {
    const Placement placement = PlaceGeoreferenced(source.get(), rgb.vrt.get(), georef, what);
    map.crs_wkt_ = placement.crs_wkt;
    warp_crs = placement.warp_crs;
    map.source_transform_ = *georef.transform;
    map.source_crs_wkt_ = georef.crs_wkt;
  } else {
    map.source_scale_ = options.mpp / PlacePlain(rgb.vrt.get(), georef, options, path);
  }

  double source_ground_mpp = 0;
  const WorkingGrid grid = PlanGrid(rgb.vrt.get(), warp_crs, options.mpp, options.max_pixels, path, &source_ground_mpp);
  const bool shrinking = options.mpp >= source_ground_mpp * (1.0 - 1e-9);
  map.rgb_ = WarpToGrid(rgb, warp_crs, grid, shrinking, options.progress, path);
  map.transform_ = grid.transform();
  if (map.georeferenced())
    map.proj_ = std::make_shared<Projections>(map.crs_wkt_, warp_crs.empty() ? "" : map.source_crs_wkt_, what);
  return map;
}

SatelliteMap SatelliteMap::FromRaster(const Image& rgb, const std::optional<GeoTransform>& transform,
                                      const std::string& crs, const MapLoadOptions& options, const std::string& name) {
  const std::string what = "map " + name;
  if (rgb.channels != 3 || rgb.width < 1 || rgb.height < 1 ||
      rgb.data.size() != static_cast<std::size_t>(rgb.channels) * rgb.width * rgb.height)
    Fail(what, ": 3 x H x W colours expected, got ", rgb.channels, " x ", rgb.height, " x ", rgb.width);
  std::size_t bad = 0;
  for (float v : rgb.data) bad += !(v >= 0.0f && v <= 1.0f);
  if (bad > 0) Fail(what, ": ", bad, " of ", rgb.data.size(), " values are not numbers within [0, 1]");
  if (!crs.empty() && !transform) Fail(what, ": a CRS without a geotransform");
  if (transform && crs.empty()) Fail(what, ": a geotransform without a CRS (pass both, or neither and the resolution)");
  // Through GDAL's in-memory file system, so that an array is placed and warped as a file is.
  EnsureGdalRegistered();
  static std::atomic<unsigned long> counter{0};
  const std::string file = "/vsimem/ecml-raster-" + std::to_string(++counter) + ".tif";
  {
    QuietGdalErrors quiet;
    GDALDriverH driver = GDALGetDriverByName("GTiff");
    if (!driver) Fail(what, ": GDAL has no GTiff driver");
    DatasetPtr ds(GDALCreate(driver, file.c_str(), rgb.width, rgb.height, 3, GDT_Float32, nullptr));
    if (!ds) Fail(what, ": cannot hold it in memory (", LastGdalError(), ")");
    if (transform) {
      std::array<double, 6> gt = transform->gt;
      OGRSpatialReference srs = ParseSrs(crs, what);
      if (GDALSetGeoTransform(ds.get(), gt.data()) != CE_None ||
          GDALSetSpatialRef(ds.get(), OGRSpatialReference::ToHandle(&srs)) != CE_None)
        Fail(what, ": cannot store its georeference (", LastGdalError(), ")");
    }
    for (int c = 0; c < 3; ++c)
      if (GDALRasterIO(GDALGetRasterBand(ds.get(), c + 1), GF_Write, 0, 0, rgb.width, rgb.height,
                       const_cast<float*>(rgb.plane(c)), rgb.width, rgb.height, GDT_Float32, 0, 0) != CE_None)
        Fail(what, ": cannot hold it in memory (", LastGdalError(), ")");
  }
  struct Unlink {
    std::string file;
    ~Unlink() {
      VSIUnlink(file.c_str());
      VSIUnlink((file + ".aux.xml").c_str());
    }
  } unlink{file};
  MapLoadOptions o = options;
  if (transform) o.source_mpp.reset();
  SatelliteMap map;
  try {
    map = Load(file, o);
  } catch (const Error& e) {  // named as the caller knows it
    std::string message = e.what();
    for (std::size_t at; (at = message.find(file)) != std::string::npos;) message.replace(at, file.size(), name);
    Fail(message);
  }
  map.source_path_ = name;
  return map;
}

SatelliteMap SatelliteMap::FromImage(Image rgb, double mpp, const GeoTransform& transform,
                                     const std::string& crs_wkt) {
  if (rgb.channels != 3 || rgb.width < 1 || rgb.height < 1)
    Fail("map image must be 3 x H x W with H, W >= 1, got ", rgb.channels, " x ", rgb.height, " x ", rgb.width);
  if (!(mpp > 0 && std::isfinite(mpp))) Fail("map resolution must be positive metres per pixel, got ", mpp);
  SatelliteMap map;
  map.rgb_ = std::move(rgb);
  map.mpp_ = mpp;
  map.transform_ = transform;
  map.source_transform_ = transform;
  map.source_is_identity_ = true;
  if (!crs_wkt.empty()) {
    EnsureGdalRegistered();
    map.crs_wkt_ = ToWkt(ParseSrs(crs_wkt, "map image"));
    map.source_crs_wkt_ = map.crs_wkt_;
    map.proj_ = std::make_shared<Projections>(map.crs_wkt_, "", "map image");
  }
  return map;
}

std::string SatelliteMap::crs_name() const {
  if (crs_wkt_.empty()) return "";
  OGRSpatialReference srs = ParseSrs(crs_wkt_, "map " + source_path_);
  const char* name = srs.GetAuthorityName(nullptr);
  const char* code = srs.GetAuthorityCode(nullptr);
  if (!(name && code) && srs.AutoIdentifyEPSG() == OGRERR_NONE) {
    name = srs.GetAuthorityName(nullptr);
    code = srs.GetAuthorityCode(nullptr);
  }
  if (name && code) return std::string(name) + ":" + code;
  return crs_wkt_;
}

EastNorth SatelliteMap::PixelToCrs(PixelXY p) const { return transform_.PixelToCrs(p); }
PixelXY SatelliteMap::CrsToPixel(EastNorth en) const { return transform_.CrsToPixel(en); }

LatLon SatelliteMap::PixelToLatLon(PixelXY p) const {
  if (!proj_)
    Fail("map ", source_path_.empty() ? "(image)" : source_path_,
         " has no georeference (pixel-only map): positions exist only in its pixel grid, not as latitude/longitude");
  return proj_->ToWgs84(PixelToCrs(p));
}

PixelXY SatelliteMap::LatLonToPixel(LatLon ll) const {
  if (!proj_)
    Fail("map ", source_path_.empty() ? "(image)" : source_path_,
         " has no georeference (pixel-only map): latitude/longitude cannot be placed on it");
  return CrsToPixel(proj_->FromWgs84(ll));
}

PixelXY SatelliteMap::PixelToSource(PixelXY p) const {
  if (source_is_identity_) return p;
  if (!georeferenced()) return {p.x * source_scale_, p.y * source_scale_};
  return source_transform_.CrsToPixel(proj_->ToSource(PixelToCrs(p)));
}

PixelXY SatelliteMap::SourceToPixel(PixelXY p) const {
  if (source_is_identity_) return p;
  if (!georeferenced()) return {p.x / source_scale_, p.y / source_scale_};
  return CrsToPixel(proj_->FromSource(source_transform_.PixelToCrs(p)));
}

EastNorth SatelliteMap::SourceCrsToCrs(EastNorth en) const {
  if (source_is_identity_ || !georeferenced()) return en;
  return proj_->FromSource(en);
}

bool SatelliteMap::TileFits(int cx, int cy, int d) const {
  const int x0 = cx - d / 2, y0 = cy - d / 2;
  return d > 0 && x0 >= 0 && y0 >= 0 && x0 + d <= width() && y0 + d <= height();
}

void SatelliteMap::RequireTile(int d) const {
  if (d <= 0) Fail("tile size must be positive, got ", d);
  if (width() < d || height() < d)
    Fail("map ", source_path_.empty() ? "(image)" : source_path_, " is ", width(), " x ", height(), " px (",
         width() * mpp_, " m x ", height() * mpp_, " m at ", mpp_, " m/px): smaller than one ", d, " x ", d,
         " px tile (", d * mpp_, " m)");
}

Image SatelliteMap::Crop(int cx, int cy, int d) const {
  RequireTile(d);
  if (!TileFits(cx, cy, d))
    Fail("map ", source_path_.empty() ? "(image)" : source_path_, ": the ", d, " x ", d,
         " px tile centred at pixel (", cx, ", ", cy, ") reaches outside the ", width(), " x ", height(), " px map");
  const int x0 = cx - d / 2, y0 = cy - d / 2;
  Image tile(rgb_.channels, d, d);
  for (int c = 0; c < rgb_.channels; ++c)
    for (int y = 0; y < d; ++y) {
      const float* src = &rgb_.data[rgb_.Index(c, y0 + y, x0)];
      std::copy(src, src + d, &tile.data[tile.Index(c, y, 0)]);
    }
  return tile;
}

Image SatelliteMap::CropPadded(int cx, int cy, int d) const {
  if (TileFits(cx, cy, d)) return Crop(cx, cy, d);
  const int x0 = cx - d / 2, y0 = cy - d / 2;
  const int ax = std::max(0, x0), ay = std::max(0, y0);
  const int bx = std::min(width(), x0 + d), by = std::min(height(), y0 + d);
  if (d <= 0 || ax >= bx || ay >= by)
    Fail("map ", source_path_.empty() ? "(image)" : source_path_, ": the ", d, " x ", d,
         " px tile centred at pixel (", cx, ", ", cy, ") lies wholly outside the ", width(), " x ", height(), " px map");
  Image tile(rgb_.channels, d, d);
  for (int c = 0; c < rgb_.channels; ++c) {
    double sum = 0;
    for (int y = ay; y < by; ++y)
      for (int x = ax; x < bx; ++x) sum += rgb_.data[rgb_.Index(c, y, x)];
    const float mean = static_cast<float>(sum / (static_cast<double>(bx - ax) * static_cast<double>(by - ay)));
    for (int y = 0; y < d; ++y)
      for (int x = 0; x < d; ++x) {
        const int mx = x0 + x, my = y0 + y;
        const bool inside = mx >= ax && mx < bx && my >= ay && my < by;
        tile.data[tile.Index(c, y, x)] = inside ? rgb_.data[rgb_.Index(c, my, mx)] : mean;
      }
  }
  return tile;
}

}  // namespace ecml::geo
