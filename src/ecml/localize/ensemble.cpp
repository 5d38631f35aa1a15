#include "ecml/localize/ensemble.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <functional>
#include <mutex>
#include <numeric>
#include <thread>
#include <utility>

#include "ecml/core/cpu.h"
#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/model/compute.h"
#include "ecml/model/image_tensor.h"
#include "ecml/search/pose_grid.h"
#include "ecml/search/posterior.h"

namespace ecml::localize {

using namespace search;  // the torch-free search this glue feeds (search/)

void CheckEnsembleMembers(const std::vector<EnsembleMember>& members) {
  if (members.empty()) Fail("an ensemble needs at least one model");
  const EnsembleMember& first = members.front();
  for (const EnsembleMember& m : members) {
    ECML_CHECK(m.model && m.renderer, "ensemble member ", m.name, " without a model or renderer");
    if (!(m.temperature > 0) || !std::isfinite(m.temperature))
      Fail("ensemble member ", m.name, ": temperature ", m.temperature, " (must be > 0)");
    if (m.quarter_turns < 0 || m.quarter_turns > 3)
      Fail("ensemble member ", m.name, ": quarter_turns ", m.quarter_turns, " (must be 0..3)");
    // An even tile's centre is a pixel corner, which turns and mirrors map onto a pixel corner.
    if ((m.quarter_turns || m.mirrored) && m.model->tile_px() % 2 != 0)
      Fail("ensemble member ", m.name, ": turned or mirrored views need an even tile size, not ", m.model->tile_px(),
           " px");
    const double mpp = m.renderer->options().mpp, first_mpp = first.renderer->options().mpp;
    if (m.model->tile_px() != first.model->tile_px() || std::abs(mpp - first_mpp) > 1e-9 * first_mpp)
      Fail("ensemble member ", m.name, ": its tiles (", m.model->tile_px(), " px at ", mpp,
           " m/px) are not those of ", first.name, " (", first.model->tile_px(), " px at ", first_mpp,
           " m/px): an ensemble's members score the same poses on the same map pixels");
  }
}

std::vector<EnsembleMember> WithQuarterTurns(const std::vector<EnsembleMember>& members, int turns) {
  if (turns != 1 && turns != 2 && turns != 4) Fail("test-time turns must be 1, 2 or 4, got ", turns);
  std::vector<EnsembleMember> out;
  for (const EnsembleMember& m : members)
    for (int k = 0; k < turns; ++k) {
      EnsembleMember v = m;
      v.quarter_turns = (m.quarter_turns + k * (4 / turns)) % 4;
      out.push_back(v);
    }
  return out;
}

std::vector<EnsembleMember> WithMirror(const std::vector<EnsembleMember>& members) {
  std::vector<EnsembleMember> out;
  for (const EnsembleMember& m : members) {
    out.push_back(m);
    EnsembleMember v = m;
    v.mirrored = !m.mirrored;
    out.push_back(v);
  }
  return out;
}

void Ensemble::Add(model::EnergyNet& net, std::string name) {
  renderers_.push_back(std::make_unique<bev::BevRenderer>(model::BevOptionsFor(net.spec())));
  members_.push_back({&net, renderers_.back().get(), net.spec().temperature, std::move(name)});
}

DensePool LoadDensePool(const std::vector<std::string>& files, int turns, const ModelLoader& load,
                        const std::string& first_field, const std::string& other_field) {
  DensePool pool;
  pool.files = files;
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::shared_ptr<model::EnergyNet> net = load(files[i]);
    if (!net->dense())
      Fail(i == 0 ? first_field : other_field, " ", files[i], ": a ", net->spec().arch,
           " model; the cascade's proposals need a dense one (arch siamese or rsl)");
    pool.ensemble.Add(*net, files[i]);
    pool.nets.push_back(std::move(net));
  }
  pool.views = pool.ensemble.Views(turns, false);
  return pool;
}

std::vector<EnsembleMember> Ensemble::Views(int turns, bool mirror) const {
  CheckEnsembleMembers(members_);
  return WithQuarterTurns(mirror ? WithMirror(members_) : members_, turns);
}

GridPose MirrorPose(const GridPose& pose, int width) {
  GridPose p = pose;
  p.x_px = width - pose.x_px;
  p.heading_deg = 180.0 - pose.heading_deg;
  return p;
}

GridPose TurnPose(const GridPose& pose, int width, int height, int quarter_turns) {
  GridPose p = pose;
  for (int k = 0; k < quarter_turns; ++k) {
    // One counter-clockwise turn of a w x h image: the corner point (u, v) goes to (v, w - u),
    // the image becomes h x w, and east turns into north (+90 degrees).
    const int x = p.x_px;
    p.x_px = p.y_px;
    p.y_px = width - x;
    std::swap(width, height);
    p.heading_deg += 90.0;
  }
  return p;
}

namespace {

/// An image [C, H, W] as `member`'s view sees it: flipped east-west when mirrored, then turned
/// counter-clockwise by its quarter turns. The map and the BEV of a view both go through here.
torch::Tensor InView(torch::Tensor image, const EnsembleMember& member) {
  if (member.mirrored) image = torch::flip(image, {2});
  if (member.quarter_turns) image = torch::rot90(image, member.quarter_turns, {1, 2});
  return image.contiguous();
}

}  // namespace

torch::Tensor SharedBevs::ViewBev(const EnsembleMember& member, double heading_deg) {
  // Undo the view: the turns added 90 degrees each, the mirror took 180 - heading.
  double heading = heading_deg - 90.0 * member.quarter_turns;
  if (member.mirrored) heading = 180.0 - heading;
  const auto key = std::make_pair(member.renderer, std::llround(heading * 1e6));
  torch::Tensor render;
  {
    std::lock_guard<std::mutex> lock(mutex_);  // renders are cheap next to a tower pass
    auto it = renders_.find(key);
    if (it == renders_.end()) {
      if (member.renderer->uses_ground_plane() && !plane_) plane_ = bev::EstimateGroundPlane(cloud_);
      const bev::GroundPlane plane = plane_.value_or(bev::GroundPlane{});
      it = renders_.emplace(key, model::ImageToTensor(member.renderer->Render(cloud_, DegToRad(heading), plane))).first;
    }
    render = it->second;
  }
  return InView(render, member);
}

int SharedBevs::renders() {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(renders_.size());
}

namespace {

std::vector<float> Scales(const std::vector<EnsembleMember>& members) {
  CheckEnsembleMembers(members);
  std::vector<float> scale;
  for (const EnsembleMember& m : members)
    scale.push_back(static_cast<float>(1.0 / (static_cast<double>(members.size()) * m.temperature)));
  return scale;
}

}  // namespace

EnsemblePoseEnergy::EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                                       const torch::Tensor& rgb, int batch_size)
    : EnsemblePoseEnergy(members, cloud, rgb, batch_size, std::make_shared<SharedBevs>(cloud),
                         std::make_shared<ViewTemplates>(members.size())) {}

EnsemblePoseEnergy::EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                                       const torch::Tensor& rgb, int batch_size, std::shared_ptr<SharedBevs> bevs,
                                       std::shared_ptr<ViewTemplates> templates)
    : members_(members), cloud_(cloud), rgb_(rgb), batch_size_(batch_size), bevs_(std::move(bevs)),
      templates_(std::move(templates)), scale_(Scales(members)) {
  ECML_CHECK(rgb.dim() == 3 && rgb.size(0) == 3, "map tensor ", rgb.sizes(), ": [3, H, W] expected");
  width_ = static_cast<int>(rgb.size(2));
  height_ = static_cast<int>(rgb.size(1));
  for (const EnsembleMember& m : members) {
    // Fails early (ecml::Error) when no point passes a member's height threshold: one render at
    // heading 0 per renderer, whatever its views.
    EnsembleMember plain = m;
    plain.quarter_turns = 0;
    plain.mirrored = false;
    bevs_->ViewBev(plain, 0.0);
    energies_.emplace_back();  // made when first asked for (View)
    turns_.push_back(m.quarter_turns);
    mirrored_.push_back(m.mirrored);
  }
  order_.resize(members.size());
  std::iota(order_.begin(), order_.end(), std::size_t{0});
  std::stable_sort(order_.begin(), order_.end(), [&members](std::size_t a, std::size_t b) {
    return members[a].model->lidar_px() > members[b].model->lidar_px();
  });
}

namespace {

/// The map's RGB [3, H, W] when its resolution is the members' (each renderer checks it again).
torch::Tensor MapRgb(const std::vector<EnsembleMember>& members, const geo::SatelliteMap& map) {
  CheckEnsembleMembers(members);
  const double mpp = members.front().renderer->options().mpp;
  if (std::abs(map.mpp() - mpp) > 1e-6 * mpp)
    Fail("map ", map.source_path().empty() ? std::string("(in memory)") : map.source_path(), ": ", map.mpp(),
         " m/px, but the ensemble works at ", mpp, " m/px");
  // The map's own pixels, not a copy (12 bytes a pixel: 64 MB on a 2,304-px map): the map
  // outlives the energy, as the scan does, and nothing writes to them.
  const Image& rgb = map.rgb();
  return torch::from_blob(const_cast<float*>(rgb.data.data()), {rgb.channels, rgb.height, rgb.width}, torch::kFloat32);
}

}  // namespace

EnsemblePoseEnergy::EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                                       const geo::SatelliteMap& map, int batch_size)
    : EnsemblePoseEnergy(members, cloud, MapRgb(members, map), batch_size) {}

ModelPoseEnergy& EnsemblePoseEnergy::View(std::size_t k) {
  if (!energies_[k]) {
    // Each view is a ModelPoseEnergy of its own map; the BEVs come from the shared renders.
    const EnsembleMember& m = members_[k];
    SharedBevs* bevs = bevs_.get();
    energies_[k] = std::make_unique<ModelPoseEnergy>(*m.model, *m.renderer, cloud_, InView(rgb_, m), batch_size_,
                                                     [bevs, m](double heading_deg) { return bevs->ViewBev(m, heading_deg); });
    energies_[k]->share_templates(&(*templates_)[k]);  // each view's own entry: views may run side by side
  }
  return *energies_[k];
}

GridPose EnsemblePoseEnergy::ViewPose(std::size_t k, const GridPose& pose) const {
  if (!turns_[k] && !mirrored_[k]) return pose;
  return TurnPose(mirrored_[k] ? MirrorPose(pose, width_) : pose, width_, height_, turns_[k]);
}

bool EnsemblePoseEnergy::NewHeadings(const std::vector<GridPose>& poses) {
  bool fresh = false;
  for (const GridPose& p : poses) fresh |= headings_seen_.insert(std::llround(p.heading_deg * 1e6)).second;
  return fresh;
}

namespace {

/// fn(order[0]), fn(order[1]), ... on `workers` threads, each taking the next index when done,
/// each with threads / workers of LibTorch's (and OpenBLAS's) threads; the caller's thread count
/// is restored after. The first exception of a worker is rethrown here.
void RunInParallel(const std::vector<std::size_t>& order, int workers, int threads,
                   const std::function<void(std::size_t)>& fn) {
  const int each = std::max(1, threads / workers);
  std::atomic<std::size_t> next{0};
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(workers));
  std::vector<std::thread> pool;
  SetBlasThreads(each);
  for (int w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      try {
        torch::set_num_threads(each);  // this thread's intra-op pool (and LibTorch's default)
        for (std::size_t i = next++; i < order.size(); i = next++) fn(order[i]);
      } catch (...) {
        errors[static_cast<std::size_t>(w)] = std::current_exception();
      }
    });
  for (std::thread& t : pool) t.join();
  model::SetComputeThreads(threads);
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace

std::vector<float> EnsemblePoseEnergy::operator()(const std::vector<GridPose>& poses) {
  std::vector<std::vector<float>> energies(energies_.size());
  const auto score_view = [&](std::size_t k) {
    std::vector<GridPose> turned;
    const std::vector<GridPose>* view = &poses;
    if (turns_[k] || mirrored_[k]) {
      turned.reserve(poses.size());
      for (const GridPose& p : poses) turned.push_back(ViewPose(k, p));
      view = &turned;
    }
    energies[k] = View(k)(*view);
  };
  const int threads = torch::get_num_threads();
  const int workers = std::min(static_cast<int>(energies_.size()), threads);
  // Only new headings cost a tower pass; the rest are look-ups not worth a thread.
  if (workers > 1 && NewHeadings(poses)) {
    RunInParallel(order_, workers, threads, score_view);
  } else {
    for (std::size_t k = 0; k < energies_.size(); ++k) score_view(k);
  }
  std::vector<float> pooled(poses.size(), 0.0f);
  for (std::size_t k = 0; k < energies_.size(); ++k)
    for (std::size_t i = 0; i < pooled.size(); ++i) pooled[i] += energies[k][i] * scale_[k];
  return pooled;
}

namespace {

/// The heading indices a grid scores at `step`: every step-th from the first, and the last of a
/// grid that is not circular (its edge is measured, not extrapolated).
std::vector<int> SampledHeadings(const PoseGrid& grid, int step) {
  std::vector<int> sampled;
  for (int h = 0; h < grid.num_headings(); h += step) sampled.push_back(h);
  if (!grid.circular() && sampled.back() != grid.num_headings() - 1) sampled.push_back(grid.num_headings() - 1);
  return sampled;
}

/// Fills the headings between sampled ones (pooled energies, heading-major, `positions` a heading)
/// by linear interpolation between their sampled neighbours (around the circle when circular).
void InterpolateHeadings(const PoseGrid& grid, const std::vector<int>& sampled, std::size_t positions,
                         std::vector<float>* energies) {
  const int nh = grid.num_headings();
  for (std::size_t s = 0; s < sampled.size(); ++s) {
    const int a = sampled[s];
    const bool last = s + 1 == sampled.size();
    if (last && !grid.circular()) break;
    const int b = last ? sampled[0] + nh : sampled[s + 1];  // b >= nh wraps to the first
    const float* ea = energies->data() + static_cast<std::size_t>(a) * positions;
    const float* eb = energies->data() + static_cast<std::size_t>(b % nh) * positions;
    for (int h = a + 1; h < b; ++h) {
      const float t = static_cast<float>(h - a) / static_cast<float>(b - a);
      float* e = energies->data() + static_cast<std::size_t>(h % nh) * positions;
      for (std::size_t i = 0; i < positions; ++i) e[i] = ea[i] + t * (eb[i] - ea[i]);
    }
  }
}

}  // namespace

std::vector<float> EnsemblePoseEnergy::ScoreGrid(const PoseGrid& grid,
                                                 const std::function<void(std::size_t, std::size_t)>& progress,
                                                 int heading_step) {
  ECML_CHECK(heading_step >= 1, "heading step ", heading_step);
  // A grid over part of the map (a region of interest, a window): scored over its crop alone, with
  // the margin the views' features see, which gives the same energies (the towers are convolutions).
  const int margin = WindowMargin();
  if (margin >= 0) {
    const int d = grid.tile_px(), half = d / 2;
    // The tile centred on corner c covers pixels c - d/2 .. c - d/2 + d - 1; the crop adds the margin.
    const int x0 = std::max(0, grid.x_min() - half - margin), x1 = std::min(width_, grid.x_max() - half + d + margin);
    const int y0 = std::max(0, grid.y_min() - half - margin), y1 = std::min(height_, grid.y_max() - half + d + margin);
    if (x0 > 0 || y0 > 0 || x1 < width_ || y1 < height_) {
      const torch::Tensor crop = rgb_.slice(1, y0, y1).slice(2, x0, x1).contiguous();
      EnsemblePoseEnergy part(members_, cloud_, crop, batch_size_, bevs_, templates_);
      const PoseGrid part_grid(x1 - x0, y1 - y0, d, grid.headings(),
                               RegionPx{grid.x_min() - x0, grid.y_min() - y0, grid.x_max() - x0, grid.y_max() - y0});
      ECML_CHECK(part_grid.num_x() == grid.num_x() && part_grid.num_y() == grid.num_y() &&
                     part_grid.num_headings() == grid.num_headings(),
                 "the crop of the grid's positions does not hold them");
      return part.ScoreGrid(part_grid, progress, heading_step);  // the same keys: Key counts from the grid's first position
    }
  }
  const std::size_t n = grid.size(), views = energies_.size();
  const std::size_t positions = static_cast<std::size_t>(grid.num_x()) * grid.num_y();
  const std::vector<int> sampled = SampledHeadings(grid, heading_step);
  const std::size_t scored = sampled.size() * positions;  // per view
  std::vector<std::vector<float>> energies(views);
  std::mutex progress_mutex;
  std::size_t view_poses_done = 0;  // over every view; progress counts poses of the grid
  const auto score_view = [&](std::size_t k) {
    std::vector<float>& out = energies[k];
    out.resize(heading_step > 1 ? n : 0);
    out.reserve(n);
    std::vector<GridPose> poses;
    for (int h : sampled) {
      grid.HeadingPoses(h, &poses);
      for (GridPose& p : poses) p = ViewPose(k, p);
      const std::vector<float> e = View(k)(poses);
      if (heading_step > 1)
        std::copy(e.begin(), e.end(), out.begin() + static_cast<std::ptrdiff_t>(static_cast<std::size_t>(h) * positions));
      else
        out.insert(out.end(), e.begin(), e.end());
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        view_poses_done += poses.size();
        progress(view_poses_done * n / (views * scored), n);
      }
    }
    energies_[k].reset();  // this view's map features and spectrum go now
  };
  const int threads = torch::get_num_threads();
  const int workers = std::min(static_cast<int>(views), threads);
  if (workers > 1) {
    RunInParallel(order_, workers, threads, score_view);
  } else {
    for (std::size_t k : order_) score_view(k);
  }
  std::vector<float> pooled(n, 0.0f);
  for (std::size_t k = 0; k < views; ++k) {  // in the views' order, as operator() pools them
    for (std::size_t i = 0; i < n; ++i) pooled[i] += energies[k][i] * scale_[k];
    std::vector<float>().swap(energies[k]);
  }
  if (heading_step > 1) InterpolateHeadings(grid, sampled, positions, &pooled);
  return pooled;
}

int EnsemblePoseEnergy::WindowMargin() const {
  int margin = 0;
  for (const EnsembleMember& m : members_) {
    const int radius = m.model->map_feature_radius();
    if (radius < 0) return -1;
    // A tile's template reaches (D - d) / 2 px beyond it, and its features `radius` px further.
    margin = std::max(margin, (m.model->lidar_px() - m.model->tile_px() + 1) / 2 + radius);
  }
  return margin;
}

namespace {

int CeilDiv(int a, int b) { return (a + b - 1) / b; }

}  // namespace

int EnsemblePoseEnergy::Windows(const PoseGrid& grid, int window) const {
  if (window <= 0 || WindowMargin() < 0) return 1;
  return CeilDiv(grid.num_x(), window) * CeilDiv(grid.num_y(), window);
}

void EnsemblePoseEnergy::ScoreWindows(const PoseGrid& grid, int window, const WindowFn& visit,
                                      const std::function<void(std::size_t, std::size_t)>& progress) {
  const bool one = Windows(grid, window) == 1;
  const int nx = one ? 1 : CeilDiv(grid.num_x(), window), ny = one ? 1 : CeilDiv(grid.num_y(), window);
  const int wx = CeilDiv(grid.num_x(), nx), wy = CeilDiv(grid.num_y(), ny);  // even windows
  std::size_t done = 0;
  for (int ty = 0; ty < ny; ++ty)
    for (int tx = 0; tx < nx; ++tx) {
      const int cx0 = grid.x_min() + tx * wx, cx1 = std::min(grid.x_max(), cx0 + wx - 1);
      const int cy0 = grid.y_min() + ty * wy, cy1 = std::min(grid.y_max(), cy0 + wy - 1);
      const PoseGrid window_grid(width_, height_, grid.tile_px(), grid.headings(), RegionPx{cx0, cy0, cx1, cy1});
      std::function<void(std::size_t, std::size_t)> window_progress;
      if (progress)
        window_progress = [&](std::size_t window_done, std::size_t) { progress(done + window_done, grid.size()); };
      const std::vector<float> pooled = ScoreGrid(window_grid, window_progress);  // over the window's crop
      const std::size_t plane =
          static_cast<std::size_t>(window_grid.num_x()) * static_cast<std::size_t>(window_grid.num_y());
      for (int h = 0; h < grid.num_headings(); ++h)
        visit(h, cx0, cy0, window_grid.num_x(), window_grid.num_y(), pooled.data() + h * plane);
      done += window_grid.size();
    }
}

bool EnsemblePoseEnergy::dense() const {
  return std::all_of(members_.begin(), members_.end(), [](const EnsembleMember& m) { return m.model->dense(); });
}

SearchResult SearchEnsemble(EnsemblePoseEnergy& energy, const PoseGrid& grid, const SearchOptions& options) {
  if (options.method != SearchMethod::kExhaustive || !energy.dense())
    return SearchEnergies([&energy](const std::vector<GridPose>& poses) { return energy(poses); }, grid, options);
  ValidateSearchOptions(options);
  const auto start = std::chrono::steady_clock::now();
  const std::size_t keep = options.max_kept_poses ? std::min(options.max_kept_poses, grid.size()) : grid.size();
  if (keep < grid.size() || energy.Windows(grid, options.window_positions) > 1) {
    // A large map: window by window into the posterior's sums, keeping the lowest energies.
    PosteriorStream stream(grid, options.posterior_temperature, keep);
    energy.ScoreWindows(
        grid, options.window_positions,
        [&stream](int h, int x0, int y0, int w, int rows, const float* e) { stream.AddWindow(h, x0, y0, w, rows, e); },
        [&options](std::size_t done, std::size_t total) {
          if (options.progress) options.progress("exhaustive search", done, total);
        });
    SearchResult result = stream.Finish();
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  }
  // Every pose of every view, view by view, so that a large map does not hold every view's
  // features at once; the search then reads the pooled energies.
  const std::vector<float> pooled = energy.ScoreGrid(grid, [&options](std::size_t done, std::size_t total) {
    if (options.progress) options.progress("exhaustive search", done, total);
  });
  SearchOptions lookup = options;
  lookup.progress = {};
  SearchResult result = SearchEnergies(
      [&](const std::vector<GridPose>& poses) {
        std::vector<float> e(poses.size());
        for (std::size_t i = 0; i < poses.size(); ++i)
          e[i] = pooled[grid.Key(poses[i].x_px, poses[i].y_px, poses[i].heading_index)];
        return e;
      },
      grid, lookup);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

SearchResult LocalizeEnsemble(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                              const geo::SatelliteMap& map, const SearchOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  ValidateSearchOptions(options);
  CheckEnsembleMembers(members);
  const int d = members.front().model->tile_px();
  CheckMapHoldsATile(map, d);
  const PoseGrid grid(map.width(), map.height(), d, options.headings, options.roi);
  EnsemblePoseEnergy energy(members, cloud, map, options.batch_size);
  SearchResult result = SearchEnsemble(energy, grid, options);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

CascadeResult CascadeEnsemble(EnsemblePoseEnergy& proposals, const PoseEnergyFn& scorer, const PoseGrid& grid,
                              const SearchOptions& options, const CascadeOptions& cascade) {
  if (!proposals.dense())
    Fail("the cascade's proposals need dense models (arch siamese or rsl): a view that is not would score "
         "every pose of the grid one by one");
  const ProposalStageFn stage = [&](const WindowVisitFn& visit) {
    proposals.ScoreWindows(grid, options.window_positions, visit, [&options](std::size_t done, std::size_t total) {
      if (options.progress) options.progress("cascade proposals", done, total);
    });
  };
  return CascadeSearch(stage, scorer, grid, options, cascade);
}

}  // namespace ecml::localize
