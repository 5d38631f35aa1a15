/// `import ecml`: the C++ core for Python (numpy in, numpy and dicts out). A thin layer: every
/// computation is the library's, as `ecml localize` and `ecml track` run it; this file only
/// converts arrays, JSON and errors. The typed signatures and docs are in ecml.pyi.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/cpu.h"
#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/localize/localizer.h"
#include "ecml/localize/report.h"
#include "ecml/track/drive_tracker.h"
#include "module_docs.h"

namespace py = pybind11;
using nlohmann::json;
using namespace ecml_python;  // the docs

namespace {

/// A file that could not be read: OSError in Python.
struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// ecml::Error as the Python exception of its kind: OSError where a file was read, else
/// ValueError (raised once the GIL is held again: these exceptions touch no Python state).
template <class Fn>
auto Checked(bool file, Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const ecml::Error& e) {
    if (file) throw FileError(e.what());
    throw py::value_error(e.what());
  }
}

py::object ToPython(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return py::none();
    case json::value_t::boolean: return py::bool_(j.get<bool>());
    case json::value_t::number_integer: return py::int_(j.get<std::int64_t>());
    case json::value_t::number_unsigned: return py::int_(j.get<std::uint64_t>());
    case json::value_t::number_float: return py::float_(j.get<double>());
    case json::value_t::string: return py::str(j.get<std::string>());
    case json::value_t::array: {
      py::list out;
      for (const json& v : j) out.append(ToPython(v));
      return std::move(out);
    }
    default: {
      py::dict out;
      for (auto it = j.begin(); it != j.end(); ++it) out[py::str(it.key())] = ToPython(it.value());
      return std::move(out);
    }
  }
}

/// [C, H, W] planes as a numpy array [H, W, C] (a copy), or [H, W] for one channel.
py::array_t<float> ToArray(const ecml::Image& image) {
  py::array_t<float> out(image.channels == 1 ? std::vector<py::ssize_t>{image.height, image.width}
                                             : std::vector<py::ssize_t>{image.height, image.width, image.channels});
  float* o = out.mutable_data();
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < image.channels; ++c) *o++ = image.at(c, y, x);
  return out;
}

/// The points of a numpy array [N, 3 or 4]: float32 [N, 4] C-contiguous and finite is read in
/// place (PointCloud::View, no copy); anything else is copied, non-finite points dropped as the
/// file readers drop them.
struct Points {
  py::array keep;  // holds the array while the cloud views it
  ecml::PointCloud cloud;
};

Points ToPoints(const py::handle& object) {
  py::array a = py::array::ensure(object);
  if (!a) throw py::value_error("points: a numpy array [N, 3] or [N, 4] expected");
  if (a.ndim() != 2 || (a.shape(1) != 3 && a.shape(1) != 4))
    throw py::value_error("points: shape [N, 3] or [N, 4] expected (x, y, z[, intensity]), got ndim " +
                          std::to_string(a.ndim()));
  if (!(a.dtype().kind() == 'f' || a.dtype().kind() == 'i' || a.dtype().kind() == 'u'))
    throw py::value_error("points: numbers expected, got dtype " + std::string(py::str(a.dtype())));
  const auto n = static_cast<std::size_t>(a.shape(0));
  const bool four = a.shape(1) == 4;
  Points p;
  auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
  const float* v = f.data();
  bool finite = true;
  for (std::size_t i = 0; i < n * a.shape(1) && finite; ++i) finite = std::isfinite(v[i]);
  if (four && finite && f.ptr() == a.ptr()) {  // the caller's own memory
    p.keep = a;
    p.cloud = ecml::PointCloud::View(reinterpret_cast<const ecml::Point*>(v), n, true);
    return p;
  }
  p.cloud.has_intensity = four;
  p.cloud.points.reserve(n);
  for (std::size_t i = 0; i < n; ++i, v += a.shape(1)) {
    const ecml::Point q{v[0], v[1], v[2], four ? v[3] : 0.0f};
    if (std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.intensity))
      p.cloud.points.push_back(q);
    else
      ++p.cloud.dropped_nonfinite;
  }
  return p;
}

/// A map on the models' working grid, shared by the Python objects that use it.
struct Map {
  std::shared_ptr<ecml::geo::SatelliteMap> map;
};

ecml::PixelXY Px(double x, double y) { return ecml::PixelXY{x, y}; }

/// A result: the JSON contract's fields as attributes (and to_dict), and the heatmap.
struct Result {
  py::dict fields;
  py::object heatmap = py::none();
};

Result MakeResult(const json& j, py::object heatmap = py::none()) { return Result{ToPython(j), std::move(heatmap)}; }

/// A Localizer and the lock that makes its calls one at a time.
struct Localizer {
  std::unique_ptr<ecml::localize::Localizer> localizer;
  std::mutex mutex;
};

ecml::localize::LocalizerOptions Options(const py::object& models, const std::string& search, const std::string& precision,
                                         int threads) {
  ecml::localize::LocalizerOptions o;
  if (!models.is_none()) {
    const std::vector<std::string> files =
        py::isinstance<py::str>(models) ? std::vector<std::string>{models.cast<std::string>()}
                                        : models.cast<std::vector<std::string>>();
    if (files.empty()) throw py::value_error("models: at least one model file, or None for the shipped models");
    o.model = files.front();
    o.ensemble_with.assign(files.begin() + 1, files.end());
  }
  // The names of the library's one table (search/search_kind.h); "default" is the Localizer's own.
  Checked(false, [&] {
    if (search != "default") o.search = ecml::ParseName<ecml::search::SearchKind>(search, "search");
    o.precision = ecml::ParseName<ecml::search::PrecisionChoice>(precision, "precision");
  });
  if (threads < 0) throw py::value_error("threads: 0 (LibTorch's default) or more");
  o.threads = threads;
  o.progress = false;
  return o;
}

struct Tracker {
  std::shared_ptr<Localizer> localizer;
  Map map;
  std::unique_ptr<ecml::track::DriveTracker> tracker;
  std::size_t frames = 0;
};

}  // namespace

PYBIND11_MODULE(ecml, m) {
  m.doc() = kModuleDoc;
  // As the CLI does first thing: large freed blocks kept for reuse (core/cpu.h), else every query
  // faults its tensors' pages in anew (a demo query took 1.8 times as long).
  ecml::KeepFreedMemoryForReuse();
  py::register_exception_translator([](std::exception_ptr e) {
    try {
      if (e) std::rethrow_exception(e);
    } catch (const FileError& error) {
      PyErr_SetString(PyExc_OSError, error.what());
    }
  });

  py::class_<Result>(m, "Localization", kLocalizationDoc)
      .def("to_dict", [](const Result& r) { return r.fields; }, "The fields as a dict (the JSON contract).")
      .def_readonly("heatmap", &Result::heatmap, "The energy surface over the map [H, W, 3] (None for a tracked frame).")
      .def_property_readonly("hypotheses", [](const Result& r) -> py::object {
        return r.fields.contains("hypotheses") ? py::object(r.fields["hypotheses"]) : py::list();
      })
      .def("__getattr__", [](const Result& r, const std::string& name) -> py::object {
        if (!r.fields.contains(name)) throw py::attribute_error("Localization has no field '" + name + "'");
        return r.fields[name.c_str()];
      })
      .def("__repr__", [](const Result& r) { return "ecml.Localization(" + py::repr(r.fields).cast<std::string>() + ")"; });

  py::class_<Map>(m, "Map", kMapDoc)
      .def_static("open", [](const std::string& path, double mpp, std::optional<double> source_mpp) {
            ecml::geo::MapLoadOptions o;
            o.mpp = mpp, o.source_mpp = source_mpp, o.progress = false;
            return Map{std::make_shared<ecml::geo::SatelliteMap>(Checked(true, [&] { return ecml::geo::SatelliteMap::Load(path, o); }))};
          }, py::arg("path"), py::arg("mpp") = ecml::kDefaultMpp, py::arg("source_mpp") = py::none())
      .def_static("from_array", [](py::array rgb, std::optional<double> mpp, std::optional<std::vector<double>> geotransform,
                                   const std::string& crs, double working_mpp) {
            if (rgb.ndim() != 3 || rgb.shape(2) != 3) throw py::value_error("rgb: an array [H, W, 3] expected");
            const bool bytes = rgb.dtype().is(py::dtype::of<std::uint8_t>());
            auto f = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(rgb);
            if (!f) throw py::value_error("rgb: numbers expected");
            ecml::Image image(3, static_cast<int>(rgb.shape(0)), static_cast<int>(rgb.shape(1)));
            const float* v = f.data();
            for (int y = 0; y < image.height; ++y)
              for (int x = 0; x < image.width; ++x)
                for (int c = 0; c < 3; ++c) image.at(c, y, x) = bytes ? *v++ / 255.0f : *v++;
            std::optional<ecml::geo::GeoTransform> t;
            if (geotransform) {
              if (geotransform->size() != 6) throw py::value_error("geotransform: six numbers (GDAL's order) expected");
              t.emplace();
              std::copy(geotransform->begin(), geotransform->end(), t->gt.begin());
            }
            ecml::geo::MapLoadOptions o;
            o.mpp = working_mpp, o.source_mpp = mpp, o.progress = false;
            return Map{std::make_shared<ecml::geo::SatelliteMap>(
                Checked(false, [&] { return ecml::geo::SatelliteMap::FromRaster(image, t, crs, o); }))};
          }, py::arg("rgb"), py::arg("mpp") = py::none(), py::arg("geotransform") = py::none(), py::arg("crs") = "",
          py::arg("working_mpp") = ecml::kDefaultMpp)
      .def_property_readonly("width", [](const Map& a) { return a.map->width(); })
      .def_property_readonly("height", [](const Map& a) { return a.map->height(); })
      .def_property_readonly("mpp", [](const Map& a) { return a.map->mpp(); })
      .def_property_readonly("crs", [](const Map& a) { return a.map->crs_name(); })
      .def_property_readonly("georeferenced", [](const Map& a) { return a.map->georeferenced(); })
      .def_property_readonly("rgb", [](const Map& a) { return ToArray(a.map->rgb()); })
      .def("pixel_to_crs", [](const Map& a, double x, double y) { const auto e = a.map->PixelToCrs(Px(x, y)); return py::make_tuple(e.easting, e.northing); })
      .def("crs_to_pixel", [](const Map& a, double e, double n) { const auto p = Checked(false, [&] { return a.map->CrsToPixel({e, n}); }); return py::make_tuple(p.x, p.y); })
      .def("pixel_to_latlon", [](const Map& a, double x, double y) { const auto l = Checked(false, [&] { return a.map->PixelToLatLon(Px(x, y)); }); return py::make_tuple(l.lat, l.lon); })
      .def("latlon_to_pixel", [](const Map& a, double lat, double lon) { const auto p = Checked(false, [&] { return a.map->LatLonToPixel({lat, lon}); }); return py::make_tuple(p.x, p.y); })
      .def("pixel_to_source", [](const Map& a, double x, double y) { const auto p = a.map->PixelToSource(Px(x, y)); return py::make_tuple(p.x, p.y); })
      .def("source_to_pixel", [](const Map& a, double x, double y) { const auto p = a.map->SourceToPixel(Px(x, y)); return py::make_tuple(p.x, p.y); });

  py::class_<Localizer, std::shared_ptr<Localizer>>(m, "Localizer", kLocalizerDoc)
      .def(py::init([](const py::object& models, const std::string& search, const std::string& precision, int threads) {
             auto l = std::make_shared<Localizer>();
             const auto o = Options(models, search, precision, threads);
             l->localizer = Checked(true, [&] { return std::make_unique<ecml::localize::Localizer>(o); });
             return l;
           }), py::arg("models") = py::none(), py::arg("search") = "default", py::arg("precision") = "auto", py::arg("threads") = 0)
      .def("localize", [](Localizer& l, const py::handle& points, const Map& map, std::optional<double> heading_deg,
                          double heading_tolerance_deg, bool heatmap) {
             const Points p = ToPoints(points);
             ecml::localize::LocalizeQuery q;
             q.heading_deg = heading_deg;
             q.heading_tolerance_deg = heading_tolerance_deg;
             q.heatmap = heatmap;
             ecml::localize::Localization fix;
             {
               py::gil_scoped_release free;
               std::lock_guard<std::mutex> lock(l.mutex);
               fix = Checked(false, [&] { return l.localizer->Run(p.cloud, *map.map, q); });
             }
             return MakeResult(ecml::localize::ToJson(fix.report), fix.heatmap ? py::object(ToArray(*fix.heatmap)) : py::none());
           }, py::arg("points"), py::arg("map"), py::arg("heading_deg") = py::none(), py::arg("heading_tolerance_deg") = 10.0,
           py::arg("heatmap") = true, kLocalizeDoc);

  m.def("read_scan", [](const std::string& path) {
          auto cloud = std::make_unique<ecml::PointCloud>(Checked(true, [&] { return ecml::io::ReadPointCloud(path); }));
          const auto n = static_cast<py::ssize_t>(cloud->size());
          float* data = reinterpret_cast<float*>(cloud->points.data());
          py::capsule owner(cloud.release(), [](void* c) { delete static_cast<ecml::PointCloud*>(c); });
          return py::array_t<float>({n, py::ssize_t{4}}, data, owner);  // the reader's memory, not a copy
        }, py::arg("path"), kReadScanDoc);
  m.def("render_bev", [](const py::handle& points, double heading_deg, int size_px, double mpp) {
          const Points p = ToPoints(points);
          ecml::bev::BevOptions o;
          o.size_px = size_px, o.mpp = mpp;
          if (!(size_px > 0 && size_px <= 4096) || !(mpp > 0 && std::isfinite(mpp)) || !std::isfinite(heading_deg))
            throw py::value_error("render_bev: size_px within 1..4096, mpp > 0 and a finite heading_deg expected");
          return ToArray(Checked(false, [&] { return ecml::bev::BevRenderer(o).Render(p.cloud, ecml::DegToRad(heading_deg)); }));
        }, py::arg("points"), py::arg("heading_deg"), py::arg("size_px") = ecml::kDefaultTilePx,
        py::arg("mpp") = ecml::kDefaultMpp, kRenderBevDoc);

  py::class_<Tracker>(m, "Tracker", kTrackerDoc)
      .def(py::init([](std::shared_ptr<Localizer> localizer, const Map& map, std::optional<double> heading_deg,
                       double heading_tolerance_deg, int particles, std::uint64_t seed) {
             if (!localizer) throw py::value_error("localizer: an ecml.Localizer expected");
             ecml::track::DriveTrackerOptions o;
             o.filter.particles = particles;
             o.filter.seed = seed;
             o.filter.initial_headings = ecml::search::HeadingRange{heading_deg, heading_tolerance_deg};
             o.heading_tolerance_deg = heading_tolerance_deg;
             auto t = std::make_unique<Tracker>(Tracker{localizer, map, nullptr});
             std::lock_guard<std::mutex> lock(localizer->mutex);
             t->tracker = Checked(false, [&] {
               ecml::track::ValidateTrackerOptions(o.filter);
               return std::make_unique<ecml::track::DriveTracker>(*localizer->localizer, *map.map, o);
             });
             return t;
           }), py::arg("localizer"), py::arg("map"), py::arg("heading_deg") = py::none(),
           py::arg("heading_tolerance_deg") = 10.0, py::arg("particles") = 2000, py::arg("seed") = 1)
      .def("step", [](Tracker& t, const py::object& points, const py::object& odometry) {
             std::optional<ecml::track::Odometry> motion;
             if (!odometry.is_none()) {
               const auto v = odometry.cast<std::vector<double>>();
               if (v.size() != 3 || !std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
                 throw py::value_error("odometry: (forward_m, left_m, turn_deg), three finite numbers");
               motion = ecml::track::Odometry{v[0], v[1], v[2]};
             }
             std::optional<Points> p;
             if (!points.is_none()) p = ToPoints(points);
             ecml::track::TrackedFrame f;
             {
               py::gil_scoped_release free;
               std::lock_guard<std::mutex> lock(t.localizer->mutex);
               f = Checked(false, [&] { return t.tracker->Step(p ? &p->cloud : nullptr, motion); });
             }
             f.index = t.frames++;
             return MakeResult(ecml::track::FrameJson(f, *t.map.map));
           }, py::arg("points"), py::arg("odometry") = py::none(), kStepDoc);
}
