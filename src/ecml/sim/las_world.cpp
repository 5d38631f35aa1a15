#include "ecml/sim/las_world.h"

#include <ogr_spatialref.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/sim/raster_io.h"

namespace ecml::sim {
namespace {

/// Running min (or max) over a centred window of `k` cells along rows then columns
/// (van Herk / Gil-Werman: three comparisons per cell whatever the window).
void MinMaxFilter(Image& im, int k, bool take_max) {
  if (k <= 1) return;
  const int w = im.width, h = im.height, r = k / 2;
  auto pick = [take_max](float a, float b) { return take_max ? std::max(a, b) : std::min(a, b); };
  const float pad = take_max ? -std::numeric_limits<float>::infinity() : std::numeric_limits<float>::infinity();
  auto run = [&](int n, auto get, auto set) {
    const int len = n + 2 * r;
    const int blocks = (len + k - 1) / k;
    std::vector<float> line(static_cast<std::size_t>(blocks) * k, pad), g(line.size()), hb(line.size());
    for (int i = 0; i < n; ++i) line[static_cast<std::size_t>(i + r)] = get(i);
    for (int b = 0; b < blocks; ++b) {
      const int s = b * k;
      g[static_cast<std::size_t>(s)] = line[static_cast<std::size_t>(s)];
      for (int i = 1; i < k; ++i) g[static_cast<std::size_t>(s + i)] = pick(g[static_cast<std::size_t>(s + i - 1)], line[static_cast<std::size_t>(s + i)]);
      hb[static_cast<std::size_t>(s + k - 1)] = line[static_cast<std::size_t>(s + k - 1)];
      for (int i = k - 2; i >= 0; --i) hb[static_cast<std::size_t>(s + i)] = pick(hb[static_cast<std::size_t>(s + i + 1)], line[static_cast<std::size_t>(s + i)]);
    }
    for (int i = 0; i < n; ++i) {
      // window [i, i + k - 1] in padded coordinates, centred on i + r
      const int lo = i, hi = std::min(i + k - 1, static_cast<int>(line.size()) - 1);
      set(i, pick(hb[static_cast<std::size_t>(lo)], g[static_cast<std::size_t>(hi)]));
    }
  };
  for (int y = 0; y < h; ++y)
    run(w, [&](int x) { return im.at(0, y, x); }, [&](int x, float v) { im.at(0, y, x) = v; });
  for (int x = 0; x < w; ++x)
    run(h, [&](int y) { return im.at(0, y, x); }, [&](int y, float v) { im.at(0, y, x) = v; });
}

/// Fills empty cells (NaN) from the nearest measured cell (two-pass chamfer propagation).
void FillFromNearest(Image& im) {
  const int w = im.width, h = im.height;
  std::vector<float> dist(im.data.size());
  for (std::size_t i = 0; i < dist.size(); ++i) dist[i] = std::isnan(im.data[i]) ? 1e9f : 0.0f;
  auto relax = [&](int x, int y, int dx, int dy, float step) {
    const int sx = x + dx, sy = y + dy;
    if (sx < 0 || sy < 0 || sx >= w || sy >= h) return;
    const std::size_t i = static_cast<std::size_t>(y) * w + x, j = static_cast<std::size_t>(sy) * w + sx;
    if (dist[j] + step < dist[i]) dist[i] = dist[j] + step, im.data[i] = im.data[j];
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) relax(x, y, -1, 0, 1), relax(x, y, 0, -1, 1), relax(x, y, -1, -1, 1.4f), relax(x, y, 1, -1, 1.4f);
  for (int y = h - 1; y >= 0; --y)
    for (int x = w - 1; x >= 0; --x) relax(x, y, 1, 0, 1), relax(x, y, 0, 1, 1), relax(x, y, 1, 1, 1.4f), relax(x, y, -1, 1, 1.4f);
}

/// Mean over a (2r+1) x (2r+1) window (summed-area table), clipped at the borders.
void BoxMean(Image& im, int r) {
  const int w = im.width, h = im.height;
  std::vector<double> sat(static_cast<std::size_t>(w + 1) * (h + 1), 0.0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      sat[static_cast<std::size_t>(y + 1) * (w + 1) + x + 1] = im.at(0, y, x) + sat[static_cast<std::size_t>(y) * (w + 1) + x + 1] +
                                                              sat[static_cast<std::size_t>(y + 1) * (w + 1) + x] - sat[static_cast<std::size_t>(y) * (w + 1) + x];
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int x0 = std::max(0, x - r), y0 = std::max(0, y - r), x1 = std::min(w, x + r + 1), y1 = std::min(h, y + r + 1);
      const double sum = sat[static_cast<std::size_t>(y1) * (w + 1) + x1] - sat[static_cast<std::size_t>(y0) * (w + 1) + x1] -
                         sat[static_cast<std::size_t>(y1) * (w + 1) + x0] + sat[static_cast<std::size_t>(y0) * (w + 1) + x0];
      im.at(0, y, x) = static_cast<float>(sum / ((x1 - x0) * (y1 - y0)));
    }
}

/// Cells without a return of their own take the intensity of the nearest measured cell.
void FillEmptyIntensity(Image& intensity, const Image& smoothed_density) {
  Image holes = intensity;
  for (std::size_t i = 0; i < holes.data.size(); ++i)
    if (!(intensity.data[i] > 0) && smoothed_density.data[i] > 0) holes.data[i] = std::numeric_limits<float>::quiet_NaN();
  FillFromNearest(holes);
  intensity = holes;
}

}  // namespace

World BuildWorldFromLas(const std::string& las_path, const std::string& ortho_path, const LasRasterOptions& options) {
  const Raster info = ReadRasterInfo(ortho_path);
  if (info.crs_wkt.empty()) Fail("file ", ortho_path, ": the orthophoto has no CRS");
  OGRSpatialReference ortho_srs;
  ortho_srs.importFromWkt(info.crs_wkt.c_str());
  if (!ortho_srs.IsProjected() || std::abs(ortho_srs.GetLinearUnits() - 1.0) > 1e-9)
    Fail("file ", ortho_path, ": the orthophoto's CRS is not projected in metres; warp it first "
         "(e.g. gdalwarp -t_srs EPSG:326NN -tr 0.5 0.5 in.tif out.tif)");
  const auto& gt = info.transform.gt;
  if (gt[2] != 0 || gt[4] != 0 || std::abs(gt[1] + gt[5]) > 1e-9 * gt[1])
    Fail("file ", ortho_path, ": the orthophoto is not north-up with square pixels; warp it first");

  PointCloud cloud = io::ReadLas(las_path);
  if (cloud.empty()) Fail("file ", las_path, ": no points");
  ortho_srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  OGRSpatialReference las_srs;
  double z_to_m = 1.0;
  std::unique_ptr<OGRCoordinateTransformation> to_ortho;
  if (cloud.crs_wkt.empty()) {
    if (options.verbose)
      log::Info(las_path, " states no CRS; assuming the orthophoto's");
  } else {
    if (las_srs.SetFromUserInput(cloud.crs_wkt.c_str()) != OGRERR_NONE)
      Fail("file ", las_path, ": its CRS '", cloud.crs_wkt.substr(0, 60), "' is not one OGR understands");
    las_srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    if (!las_srs.IsProjected()) Fail("file ", las_path, ": its CRS is not projected (geographic LAS is not supported)");
    z_to_m = las_srs.GetLinearUnits();  // heights share the horizontal unit (e.g. US feet)
    if (!las_srs.IsSame(&ortho_srs)) to_ortho.reset(OGRCreateCoordinateTransformation(&las_srs, &ortho_srs));
    if (!las_srs.IsSame(&ortho_srs) && !to_ortho)
      Fail("file ", las_path, ": no transformation from its CRS to the orthophoto's");
    if (options.verbose && std::abs(z_to_m - 1.0) > 1e-9)
      log::Info(las_path, " is in ", las_srs.GetAttrValue("UNIT") ? las_srs.GetAttrValue("UNIT") : "non-metre units",
                "; heights scaled by ", z_to_m, " to metres");
  }
  std::vector<double> xs(cloud.size()), ys(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) xs[i] = cloud.points[i].x, ys[i] = cloud.points[i].y;
  if (to_ortho && !to_ortho->Transform(static_cast<int>(xs.size()), xs.data(), ys.data()))
    Fail("file ", las_path, ": reprojecting the points to the orthophoto's CRS failed");

  // Grid: the orthophoto's pixels covering the points.
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (std::size_t i = 0; i < xs.size(); ++i)
    xmin = std::min(xmin, xs[i]), xmax = std::max(xmax, xs[i]), ymin = std::min(ymin, ys[i]), ymax = std::max(ymax, ys[i]);
  const double mpp = gt[1];
  const int col0 = std::max(0, static_cast<int>(std::floor((xmin - options.margin_m - gt[0]) / mpp)));
  const int col1 = std::min(info.source_width, static_cast<int>(std::ceil((xmax + options.margin_m - gt[0]) / mpp)));
  const int row0 = std::max(0, static_cast<int>(std::floor((gt[3] - ymax - options.margin_m) / mpp)));
  const int row1 = std::min(info.source_height, static_cast<int>(std::ceil((gt[3] - ymin + options.margin_m) / mpp)));
  if (col1 - col0 < 16 || row1 - row0 < 16)
    Fail("file ", las_path, ": its points (E ", xmin, "..", xmax, ", N ", ymin, "..", ymax,
         " in the orthophoto's CRS) overlap less than 16 x 16 pixels of ", ortho_path);
  Raster ortho = ReadRaster(ortho_path, {col0, row0, col1 - col0, row1 - row0});
  const int w = ortho.image.width, h = ortho.image.height;

  Image top(1, h, w, std::numeric_limits<float>::quiet_NaN()), low = top;
  Image intensity(1, h, w, 0.0f), density(1, h, w, 0.0f);
  float max_intensity = 0;
  for (const Point& p : cloud.points) max_intensity = std::max(max_intensity, p.intensity);
  const float iscale = max_intensity > 255.5f ? 255.0f / 65535.0f : 1.0f;
  const auto& ogt = ortho.transform.gt;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const int c = static_cast<int>(std::floor((xs[i] - ogt[0]) / mpp));
    const int r = static_cast<int>(std::floor((ogt[3] - ys[i]) / mpp));
    if (c < 0 || r < 0 || c >= w || r >= h) continue;
    const float z = static_cast<float>(cloud.points[i].z * z_to_m);
    float& t = top.at(0, r, c);
    float& l = low.at(0, r, c);
    if (std::isnan(t) || z > t) t = z;
    if (std::isnan(l) || z < l) l = z;
    intensity.at(0, r, c) += cloud.points[i].intensity * iscale;
    density.at(0, r, c) += 1;
  }
  for (std::size_t i = 0; i < intensity.data.size(); ++i)
    if (density.data[i] > 0) intensity.data[i] /= density.data[i];
  // Returns per cell averaged over a small window: a sparse survey leaves single empty cells
  // that are no gap; density 0 then means no return within about a metre (water, real gaps).
  BoxMean(density, std::max(1, static_cast<int>(std::lround(options.density_window_m / mpp / 2))));
  FillEmptyIntensity(intensity, density);
  FillFromNearest(top);
  FillFromNearest(low);
  const int k = std::max(3, static_cast<int>(std::lround(options.dtm_window_m / mpp)) | 1);
  MinMaxFilter(low, k, false);  // opening: erosion ...
  MinMaxFilter(low, k, true);   // ... then dilation
  for (std::size_t i = 0; i < low.data.size(); ++i) low.data[i] = std::min(low.data[i], top.data[i]);

  World world;
  world.name = "las:" + las_path;
  world.mpp = mpp;
  world.transform = ortho.transform;
  world.crs_wkt = ortho.crs_wkt;
  const Image& img = ortho.image;
  float img_max = 0;
  for (float v : img.data) img_max = std::max(img_max, v);
  const float scale = img_max > 255.5f ? 1.0f / 65535.0f : img_max > 1.5f ? 1.0f / 255.0f : 1.0f;
  world.rgb = Image(3, h, w);
  for (int c = 0; c < 3; ++c)
    for (std::size_t i = 0; i < static_cast<std::size_t>(w) * h; ++i)
      world.rgb.plane(c)[i] = std::clamp(img.plane(std::min(c, img.channels - 1))[i] * scale, 0.0f, 1.0f);
  world.dsm = std::move(top);
  world.dtm = std::move(low);
  world.intensity = std::move(intensity);
  for (float& v : world.intensity.data) v = std::clamp(v / 255.0f, 0.0f, 1.0f);
  world.density = std::move(density);
  DeriveDrivable(world);
  world.Validate(las_path);
  return world;
}

}  // namespace ecml::sim
