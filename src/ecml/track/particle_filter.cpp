#include "ecml/track/particle_filter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/search/posterior.h"

namespace ecml::track {

namespace {

/// Degrees wrapped to [-180, 180).
double WrapDeg(double deg) {
  double d = std::fmod(deg + 180.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

/// The weighted circular mean of headings (degrees) and its mean resultant length R.
std::pair<double, double> CircularMean(const std::vector<Particle>& ps, const std::vector<int>& members) {
  double c = 0, s = 0, w = 0;
  for (int i : members) {
    c += ps[i].weight * std::cos(DegToRad(ps[i].heading_deg));
    s += ps[i].weight * std::sin(DegToRad(ps[i].heading_deg));
    w += ps[i].weight;
  }
  if (w <= 0) return {0.0, 0.0};
  return {RadToDeg(std::atan2(s, c)), std::hypot(c, s) / w};
}

}  // namespace

void ValidateTrackerOptions(const TrackerOptions& o) {
  if (o.particles < 10) Fail("`particles` must be at least 10, got ", o.particles);
  if (!(o.temperature > 0) || !std::isfinite(o.temperature)) Fail("`temperature` must be > 0, got ", o.temperature);
  const MotionNoise& n = o.noise;
  for (double v : {n.position_m, n.position_fraction, n.heading_deg, n.heading_fraction, n.heading_per_m_deg})
    if (!(v >= 0) || !std::isfinite(v)) Fail("`noise`: every motion noise must be a finite number >= 0");
  if (o.support_margin_px < 0 || o.min_support_px < 1 || o.support_margin_deg < 0 || o.min_support_deg < 0)
    Fail("`support_margin_px`, `support_margin_deg` and `min_support_deg` must be >= 0, `min_support_px` >= 1");
  if (!(o.max_support_share > 0 && o.max_support_share <= 1)) Fail("`max_support_share` must be within (0, 1]");
  if (!(o.support_heading_quantile > 0 && o.support_heading_quantile <= 1))
    Fail("`support_heading_quantile` must be within (0, 1]");
  if (!(o.mode_radius_m > 0)) Fail("`mode_radius_m` must be > 0");
  if (o.max_modes < 1) Fail("`max_modes` must be >= 1");
  if (!(o.converged_std_m > 0) || !(o.converged_mass > 0 && o.converged_mass <= 1))
    Fail("`converged_std_m` must be > 0 and `converged_mass` within (0, 1]");
  if (!(o.agreement_fast > 0 && o.agreement_fast <= 1) || !(o.agreement_slow > 0 && o.agreement_slow <= 1))
    Fail("`agreement_fast` and `agreement_slow` must be within (0, 1]");
  if (!(o.lost_ratio >= 0) || o.lost_frames < 1) Fail("`lost_ratio` must be >= 0 and `lost_frames` >= 1");
  if (!(o.reseed_share > 0 && o.reseed_share <= 1)) Fail("`reseed_share` must be within (0, 1]");
  if (!(o.reseed_min_confidence >= 0 && o.reseed_min_confidence <= 1))
    Fail("`reseed_min_confidence` must be within [0, 1]");
  if (!(o.reseed_tolerance_deg >= 0) || !std::isfinite(o.min_agreement))
    Fail("`reseed_tolerance_deg` must be >= 0 and `min_agreement` finite");
}

ParticleFilter::ParticleFilter(const TrackerOptions& options, int map_width, int map_height, int tile_px, double mpp)
    : options_(options),
      width_(map_width),
      height_(map_height),
      tile_px_(tile_px),
      mpp_(mpp),
      whole_(map_width, map_height, tile_px, search::HeadingRange{}),
      rng_(options.seed) {
  ValidateTrackerOptions(options);
  if (!(mpp > 0)) Fail("tracker: metres per pixel must be > 0, got ", mpp);
}

Odometry OdometryFromVelocities(double vf0, double vl0, double wz0, double vf1, double vl1, double wz1, double dt) {
  Odometry o;
  if (!(dt > 0) || !std::isfinite(dt)) return o;
  o.forward_m = 0.5 * (vf0 + vf1) * dt;
  o.left_m = 0.5 * (vl0 + vl1) * dt;
  o.turn_deg = RadToDeg(0.5 * (wz0 + wz1) * dt);
  o.turn_uncertainty_deg = RadToDeg(0.5 * std::abs(wz1 - wz0) * dt);
  return o;
}

void ParticleFilter::Predict(const Odometry& odo) {
  const MotionNoise& n = options_.noise;
  const double d = std::hypot(odo.forward_m, odo.left_m);
  const double sigma_m = n.position_m + n.position_fraction * d;
  const double sigma_deg = n.heading_deg + n.heading_fraction * std::abs(odo.turn_deg) + n.heading_per_m_deg * d +
                           odo.turn_uncertainty_deg;
  std::normal_distribution<double> gauss(0.0, 1.0);
  const double x_lo = whole_.x_min(), x_hi = whole_.x_max(), y_lo = whole_.y_min(), y_hi = whole_.y_max();
  for (Particle& p : particles_) {
    const double turn = odo.turn_deg + sigma_deg * gauss(rng_);
    const double f = odo.forward_m + sigma_m * gauss(rng_), l = odo.left_m + sigma_m * gauss(rng_);
    const double mid = DegToRad(p.heading_deg + 0.5 * turn);
    const double east = f * std::cos(mid) - l * std::sin(mid), north = f * std::sin(mid) + l * std::cos(mid);
    p.x_px = std::clamp(p.x_px + east / mpp_, x_lo, x_hi);
    p.y_px = std::clamp(p.y_px - north / mpp_, y_lo, y_hi);  // rows grow southward
    p.heading_deg = WrapDeg(p.heading_deg + turn);
  }
}

void ParticleFilter::Seed(const search::SearchResult& global, std::size_t count) {
  if (global.scored.empty()) Fail("tracker: the global search scored no pose");
  const std::vector<double> p = search::BoltzmannProbabilities(global.scored, options_.temperature);
  std::discrete_distribution<std::size_t> draw(p.begin(), p.end());
  std::uniform_real_distribution<double> jitter(-0.5, 0.5);
  const std::size_t n = static_cast<std::size_t>(options_.particles);
  if (particles_.size() != n) particles_.assign(n, Particle{});
  // Reseeding replaces randomly chosen particles (after resampling they carry equal weights).
  std::vector<std::size_t> slots(n);
  std::iota(slots.begin(), slots.end(), 0);
  if (count < n) std::shuffle(slots.begin(), slots.end(), rng_);
  for (std::size_t k = 0; k < std::min(count, n); ++k) {
    const search::ScoredPose& s = global.scored[draw(rng_)];
    Particle& q = particles_[slots[k]];
    q.x_px = std::clamp(s.x_px + jitter(rng_), double(whole_.x_min()), double(whole_.x_max()));
    q.y_px = std::clamp(s.y_px + jitter(rng_), double(whole_.y_min()), double(whole_.y_max()));
    q.heading_deg = WrapDeg(s.heading_deg + jitter(rng_));
  }
  for (Particle& q : particles_) q.weight = 1.0 / static_cast<double>(n);
}

std::vector<std::vector<int>> ParticleFilter::ModeMembers(std::vector<BeliefMode>* modes) const {
  // Greedy: the heaviest particle not yet in a mode seeds one; every particle within the mode
  // radius of a seed joins the nearest such seed.
  const double r_px = options_.mode_radius_m / mpp_, r2 = r_px * r_px;
  std::vector<int> order(particles_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return particles_[a].weight > particles_[b].weight; });
  std::vector<int> seeds;
  std::vector<std::vector<int>> members;
  for (int i : order) {
    const Particle& p = particles_[i];
    int best = -1;
    double best_d2 = r2;
    for (std::size_t m = 0; m < seeds.size(); ++m) {
      const Particle& s = particles_[seeds[m]];
      const double d2 = (p.x_px - s.x_px) * (p.x_px - s.x_px) + (p.y_px - s.y_px) * (p.y_px - s.y_px);
      if (d2 <= best_d2) best = static_cast<int>(m), best_d2 = d2;
    }
    if (best < 0) {
      seeds.push_back(i);
      members.push_back({i});
    } else {
      members[best].push_back(i);
    }
  }
  if (modes) {
    modes->clear();
    for (const std::vector<int>& mem : members) {
      BeliefMode m;
      double w = 0, x = 0, y = 0;
      for (int i : mem) w += particles_[i].weight, x += particles_[i].weight * particles_[i].x_px,
                        y += particles_[i].weight * particles_[i].y_px;
      if (w <= 0) w = 1e-300;
      m.x_px = x / w;
      m.y_px = y / w;
      double xx = 0, xy = 0, yy = 0;
      for (int i : mem) {
        const double dx = particles_[i].x_px - m.x_px, dy = particles_[i].y_px - m.y_px;
        xx += particles_[i].weight * dx * dx, xy += particles_[i].weight * dx * dy, yy += particles_[i].weight * dy * dy;
      }
      xx /= w, xy /= w, yy /= w;
      const double tr = xx + yy, det = xx * yy - xy * xy;
      const double top = 0.5 * tr + std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
      m.std_m = std::sqrt(std::max(0.0, top)) * mpp_;
      m.heading_deg = CircularMean(particles_, mem).first;
      m.probability = w;
      m.particles = static_cast<int>(mem.size());
      modes->push_back(m);
    }
  }
  return members;
}

search::PoseGrid ParticleFilter::SupportGrid(const std::vector<int>& members) const {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  double cx = 0, cy = 0;
  for (int i : members) {
    const Particle& p = particles_[i];
    x0 = std::min(x0, p.x_px), x1 = std::max(x1, p.x_px), y0 = std::min(y0, p.y_px), y1 = std::max(y1, p.y_px);
    cx += p.x_px, cy += p.y_px;
  }
  cx /= members.size(), cy /= members.size();
  const int m = options_.support_margin_px, r = options_.min_support_px;
  const search::RegionPx roi{
      std::max(whole_.x_min(), static_cast<int>(std::floor(std::min(x0 - m, cx - r)))),
      std::max(whole_.y_min(), static_cast<int>(std::floor(std::min(y0 - m, cy - r)))),
      std::min(whole_.x_max(), static_cast<int>(std::ceil(std::max(x1 + m, cx + r)))),
      std::min(whole_.y_max(), static_cast<int>(std::ceil(std::max(y1 + m, cy + r))))};
  const double mean = CircularMean(particles_, members).first;
  // The headings' extent: the weighted quantile of the particles' distance from the mean heading,
  // not their maximum, which a few stray particles set (each heading costs a tower pass per view);
  // the strays are scored at the support's nearest heading.
  std::vector<std::pair<double, double>> off;  // (|heading - mean|, weight)
  off.reserve(members.size());
  double total = 0;
  for (int i : members) {
    off.emplace_back(std::abs(WrapDeg(particles_[i].heading_deg - mean)), particles_[i].weight);
    total += particles_[i].weight;
  }
  std::sort(off.begin(), off.end());
  double spread = off.empty() ? 0.0 : off.back().first, cum = 0;
  for (const auto& [d, w] : off)
    if ((cum += w) >= options_.support_heading_quantile * total) {
      spread = d;
      break;
    }
  const double tolerance =
      std::max<double>(options_.min_support_deg, std::ceil(spread) + options_.support_margin_deg);
  const search::HeadingRange headings{std::round(mean), tolerance >= 180 ? 180.0 : tolerance};
  return search::PoseGrid(width_, height_, tile_px_, headings, roi);
}

double ParticleFilter::Weigh(const ScoreFn& score, std::size_t* poses_scored, bool* pruned) {
  std::vector<std::vector<int>> groups = ModeMembers(nullptr);
  // The heaviest modes only, each over its own support: the belief after a cold start on a large
  // map can hold a thousand modes, and one support over them all is a search of the whole map.
  // The particles of the lighter modes are dropped (a lost belief is found again by reseeding).
  const auto mass = [&](const std::vector<int>& g) {
    double w = 0;
    for (int i : g) w += particles_[i].weight;
    return w;
  };
  std::stable_sort(groups.begin(), groups.end(),
                   [&](const std::vector<int>& a, const std::vector<int>& b) { return mass(a) > mass(b); });
  *pruned = groups.size() > static_cast<std::size_t>(options_.max_modes);
  if (*pruned) {
    for (std::size_t g = options_.max_modes; g < groups.size(); ++g)
      for (int i : groups[g]) particles_[i].weight = 0;
    groups.resize(options_.max_modes);
  }
  std::vector<search::PoseGrid> grids;
  for (const std::vector<int>& g : groups) grids.push_back(SupportGrid(g));
  std::size_t positions = 0;
  for (const search::PoseGrid& g : grids) positions += static_cast<std::size_t>(g.num_x()) * g.num_y();
  const std::size_t whole = static_cast<std::size_t>(whole_.num_x()) * whole_.num_y();
  if (positions > options_.max_support_share * static_cast<double>(whole)) {
    std::vector<int> all;
    for (const std::vector<int>& g : groups) all.insert(all.end(), g.begin(), g.end());
    groups = {all};
    grids = {SupportGrid(all)};
  }
  std::vector<double> log_w(particles_.size(), -std::numeric_limits<double>::infinity());
  double agreement = 0, weight = 0;
  *poses_scored = 0;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const search::PoseGrid& grid = grids[g];
    const std::vector<float> e = score(grid);
    if (e.size() != grid.size()) Fail("tracker: the energies of a support do not match its grid");
    *poses_scored += e.size();
    double mean = 0, m2 = 0;
    for (float v : e) {
      if (!std::isfinite(v)) Fail("tracker: a non-finite energy");
      mean += v;
    }
    mean /= static_cast<double>(e.size());
    for (float v : e) m2 += (v - mean) * (v - mean);
    const double sd = std::sqrt(m2 / static_cast<double>(e.size())) + 1e-9;
    for (int i : groups[g]) {
      const Particle& p = particles_[i];
      const int x = std::clamp(static_cast<int>(std::lround(p.x_px)), grid.x_min(), grid.x_max());
      const int y = std::clamp(static_cast<int>(std::lround(p.y_px)), grid.y_min(), grid.y_max());
      int h = static_cast<int>(std::lround(WrapDeg(p.heading_deg - grid.HeadingDeg(0))));
      h = grid.circular() ? ((h % 360) + 360) % 360 : std::clamp(h, 0, grid.num_headings() - 1);
      const double energy = e[grid.Key(x, y, h)];
      log_w[i] = std::log(std::max(p.weight, 1e-300)) - energy / options_.temperature;  // dropped: stays -inf
      agreement += p.weight * (mean - energy) / sd;
      weight += p.weight;
    }
  }
  const double top = *std::max_element(log_w.begin(), log_w.end());
  double z = 0;
  for (std::size_t i = 0; i < particles_.size(); ++i) z += (particles_[i].weight = std::exp(log_w[i] - top));
  for (Particle& p : particles_) p.weight /= z;
  return weight > 0 ? agreement / weight : 0.0;
}

void ParticleFilter::Resample() {
  // Systematic resampling.
  const std::size_t n = particles_.size();
  std::vector<Particle> out;
  out.reserve(n);
  std::uniform_real_distribution<double> u(0.0, 1.0 / static_cast<double>(n));
  double target = u(rng_), cum = 0;
  std::size_t i = 0;
  for (std::size_t k = 0; k < n; ++k) {
    while (i + 1 < n && cum + particles_[i].weight < target) cum += particles_[i++].weight;
    out.push_back(particles_[i]);
    out.back().weight = 1.0 / static_cast<double>(n);
    target += 1.0 / static_cast<double>(n);
  }
  particles_ = std::move(out);
}

Belief ParticleFilter::Summarize() const {
  Belief b;
  b.initialized = initialized();
  if (!b.initialized) return b;
  ModeMembers(&b.modes);
  std::sort(b.modes.begin(), b.modes.end(),
            [](const BeliefMode& a, const BeliefMode& c) { return a.probability > c.probability; });
  const BeliefMode& main = b.modes.front();
  b.x_px = main.x_px, b.y_px = main.y_px, b.heading_deg = main.heading_deg;
  double x = 0, y = 0;
  for (const Particle& p : particles_) x += p.weight * p.x_px, y += p.weight * p.y_px;
  double ee = 0, en = 0, nn = 0;
  for (const Particle& p : particles_) {
    const double de = (p.x_px - x) * mpp_, dn = -(p.y_px - y) * mpp_;
    ee += p.weight * de * de, en += p.weight * de * dn, nn += p.weight * dn * dn;
  }
  b.covariance_m2[0] = ee, b.covariance_m2[1] = en, b.covariance_m2[2] = en, b.covariance_m2[3] = nn;
  std::vector<int> all(particles_.size());
  std::iota(all.begin(), all.end(), 0);
  const double r = std::clamp(CircularMean(particles_, all).second, 1e-12, 1.0);
  b.heading_std_deg = RadToDeg(std::sqrt(-2.0 * std::log(r)));
  b.converged = main.probability >= options_.converged_mass && main.std_m <= options_.converged_std_m;
  b.agreement_fast = fast_, b.agreement_slow = slow_;
  return b;
}

void ParticleFilter::set_support_heading_quantile(double quantile) {
  if (!(quantile > 0 && quantile <= 1)) Fail("`support_heading_quantile` must be within (0, 1], got ", quantile);
  options_.support_heading_quantile = quantile;
}

Belief ParticleFilter::Step(const std::optional<Odometry>& odometry, const ScoreFn& score,
                            const GlobalSearchFn& global) {
  if (!initialized()) {
    if (!score) return Summarize();  // no usable scan yet: still no belief
    const search::SearchResult r = global(options_.initial_headings);
    Seed(r, static_cast<std::size_t>(options_.particles));
    Belief b = Summarize();
    b.measured = b.global_search = true;
    b.poses_scored = r.pairs_scored;
    b.effective_particles = options_.particles;
    return b;
  }
  if (odometry) Predict(*odometry);
  ++frames_since_reseed_;
  if (!score) return Summarize();
  std::size_t scored = 0;
  bool pruned = false;
  const double agreement = Weigh(score, &scored, &pruned);
  if (agreements_++ == 0) {
    fast_ = slow_ = agreement;
  } else {
    fast_ += options_.agreement_fast * (agreement - fast_);
    slow_ += options_.agreement_slow * (agreement - slow_);
  }
  double sum2 = 0;
  for (const Particle& p : particles_) sum2 += p.weight * p.weight;
  const double ess = 1.0 / sum2;
  if (pruned || ess < 0.5 * options_.particles) Resample();
  // Lost: the scans agree with the belief far less than they did (the fast average well below the
  // slow one), or weakly, for some frames in a row.
  const bool lost = (slow_ > 0 && fast_ < options_.lost_ratio * slow_) || fast_ < options_.min_agreement;
  low_frames_ = lost ? low_frames_ + 1 : 0;
  bool reseeded = false, searched = false;
  double global_confidence = 0;
  std::size_t global_poses = 0;
  if (low_frames_ >= options_.lost_frames && frames_since_reseed_ >= options_.min_frames_between_reseeds) {
    // A global search over the map; when it finds a confident mode away from the belief, it seeds
    // part of the particles again, and the next frames' energies choose between the old belief
    // and the new mode. An uninformative scan (a flat posterior) seeds nothing.
    const Belief before = Summarize();
    search::HeadingRange headings = options_.initial_headings;
    if (headings.prior_deg) headings = search::HeadingRange{std::round(before.heading_deg), options_.reseed_tolerance_deg};
    const search::SearchResult r = global(headings);
    searched = true;
    global_poses = r.pairs_scored;
    const search::Posterior post = search::ComputePosterior(r, mpp_, options_.temperature);
    global_confidence = post.confidence;
    const double away_px = std::hypot(r.best.x_px - before.x_px, r.best.y_px - before.y_px);
    if (global_confidence >= options_.reseed_min_confidence && away_px * mpp_ > options_.mode_radius_m) {
      if (!pruned && ess >= 0.5 * options_.particles) Resample();
      Seed(r, static_cast<std::size_t>(std::lround(options_.reseed_share * options_.particles)));
      reseeded = true;
    }
    low_frames_ = 0;
    frames_since_reseed_ = 0;
  }
  Belief b = Summarize();
  b.measured = true;
  b.agreement = agreement;
  b.effective_particles = ess;
  b.global_search = searched;
  b.reseeded = reseeded;
  b.global_confidence = global_confidence;
  b.lost = lost;
  b.poses_scored = scored + global_poses;
  return b;
}

}  // namespace ecml::track
