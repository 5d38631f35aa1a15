#pragma once
/// A Bayes filter over the vehicle's pose (x, y, heading) along a drive: particles moved by
/// odometry and weighted by the learned energy's Boltzmann distribution exp(-E / T) over poses.
///   filter = ParticleFilter(options)
///   belief = filter.Step(odometry, score, global)   per frame: predict, weigh, resample
/// A particle filter rather than a histogram over the pose grid: its cost and memory follow the
/// belief, not the map (a 2,304-px map's grid at 1 px and 1 degree holds 1.8 G poses over the full
/// circle), and odometry moves it by fractions of a pixel without smearing a grid. The energies
/// still come from the dense pose grid: once per frame over each mode's support (a small region
/// and heading range around its particles), each particle reading the pose nearest to it.
///
/// Cold start: the first frame's one-shot posterior over the whole map (with a compass prior, or
/// the full circle) seeds the particles. Kidnapping: a frame agrees with the belief when its
/// particles sit in the low energies of their own support (`agreement`, the support's energies'
/// standard scores at the particles); when a fast average of it falls well below a slow one for
/// some frames, a global one-shot search seeds part of the particles again (augmented MCL).
/// Torch-free: the energies come through callbacks (localize::Localizer in `ecml track`).
#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <vector>

#include "ecml/search/pose_grid.h"
#include "ecml/search/search.h"

namespace ecml::track {

/// The motion between two frames in the vehicle frame of the first: metres forward (+x) and
/// left (+y), and the heading change, degrees counter-clockwise.
struct Odometry {
  double forward_m = 0, left_m = 0, turn_deg = 0;
  /// How uncertain the turn is beyond the motion noise, degrees (one standard deviation): rates
  /// sampled only at the frames say little about a turn whose rate changed between them.
  double turn_uncertainty_deg = 0;
};

/// Noise of the motion model per frame, standard deviations: a floor plus a share of the motion.
struct MotionNoise {
  double position_m = 0.3;         ///< along and across the motion, every frame
  double position_fraction = 0.05; ///< ... plus this share of the distance moved
  double heading_deg = 0.5;        ///< every frame
  double heading_fraction = 0.05;  ///< ... plus this share of the turn
  double heading_per_m_deg = 0.05; ///< ... plus this much per metre moved (yaw-rate bias)
};

struct TrackerOptions {
  int particles = 2000;
  double temperature = 1.0;  ///< of the measurement likelihood exp(-E / T)
  MotionNoise noise;
  /// The first frame's headings: a compass prior and tolerance, or none (the full circle).
  search::HeadingRange initial_headings;
  /// Each mode's support is its particles' extent grown by this many pixels on every side ...
  int support_margin_px = 4;
  int min_support_px = 12;     ///< ... and at least this many pixels from the mode's centre
  int support_margin_deg = 2;  ///< headings: the particles' extent grown by this many degrees ...
  int min_support_deg = 4;     ///< ... and at least this many degrees from the mode's heading
  /// The particles' heading extent is this weighted quantile of their distance from the mode's
  /// mean heading (1: all of them; 0.99 scored 23% fewer poses a frame on a simulated suburb
  /// drive, but tracked the stadium validation fold worse: 6.03 px mean against 4.15).
  double support_heading_quantile = 1.0;
  /// Supports larger than this share of the map's positions are scored as one grid over the
  /// whole map (no cheaper than one search).
  double max_support_share = 0.5;
  double mode_radius_m = 15.0;  ///< particles this close to a mode's seed belong to it
  /// The heaviest modes are scored, each over its own support; the particles of the others are
  /// dropped (a cold start on a town-sized map leaves hundreds of modes).
  int max_modes = 16;
  double converged_std_m = 4.0; ///< converged: the main mode's position spread at most this ...
  double converged_mass = 0.9;  ///< ... and holds at least this share of the belief
  // Kidnapping.
  double agreement_fast = 0.5;   ///< smoothing of the fast average of the agreement
  double agreement_slow = 0.05;  ///< ... and of the slow one
  double lost_ratio = 0.5;       ///< lost: the fast average below this share of the slow one ...
  /// ... or below this (the scans agree weakly; chosen on the stadium validation fold: the median
  /// agreement of frames within 10 px was 3.1 there, of the others 1.3) ...
  double min_agreement = 2.0;
  int lost_frames = 3;           ///< ... for this many frames in a row: a global search
  /// The global search reseeds when its posterior's confidence reaches this and its best pose
  /// lies beyond the mode radius from the belief's ...
  double reseed_min_confidence = 0.2;
  double reseed_share = 0.5;     ///< ... this share of the particles
  /// With a compass at the start, the global searches of a lost belief look within this many
  /// degrees of its heading (the full circle without one).
  double reseed_tolerance_deg = 20.0;
  int min_frames_between_reseeds = 5;
  std::uint64_t seed = 1;
};

/// Throws ecml::Error naming the field when `options` cannot make a filter.
void ValidateTrackerOptions(const TrackerOptions& options);

struct Particle {
  double x_px = 0, y_px = 0;  ///< tile centre, map pixel corners (working grid)
  double heading_deg = 0;     ///< counter-clockwise from east
  double weight = 0;          ///< normalised over the particles
};

/// A mode of the belief: the weighted mean of its particles.
struct BeliefMode {
  double x_px = 0, y_px = 0, heading_deg = 0;
  double probability = 0;  ///< the share of the belief's weight it holds
  double std_m = 0;        ///< its position spread: the root of its covariance's larger eigenvalue
  int particles = 0;
};

struct Belief {
  bool initialized = false;
  /// The estimate: the main (heaviest) mode's mean.
  double x_px = 0, y_px = 0, heading_deg = 0;
  /// Position covariance of the whole belief, map metres, x east / y north, {ee, en, ne, nn}.
  double covariance_m2[4] = {0, 0, 0, 0};
  double heading_std_deg = 0;  ///< circular standard deviation of the whole belief's heading
  std::vector<BeliefMode> modes;  ///< by probability, heaviest first
  bool converged = false;
  /// The frame's agreement with the belief (standard scores of the support's energies at the
  /// particles, weighted; higher: the particles sit lower) and its fast and slow averages.
  double agreement = 0, agreement_fast = 0, agreement_slow = 0;
  bool measured = false;     ///< the frame's scan weighed the particles (false: motion only)
  bool global_search = false;  ///< the frame ran a global search (the cold start, or a lost belief's)
  bool reseeded = false;     ///< the global search seeded part of the particles again
  double global_confidence = 0;  ///< the posterior confidence of a lost belief's global search
  bool lost = false;         ///< the scans agree with the belief far less than before, or weakly
  double effective_particles = 0;  ///< 1 / sum w^2 before resampling
  std::size_t poses_scored = 0;    ///< energies the frame computed
};

class ParticleFilter {
 public:
  /// The pooled energy of every pose of `grid` for the frame's scan, indexed by grid.Key.
  using ScoreFn = std::function<std::vector<float>(const search::PoseGrid& grid)>;
  /// The one-shot search of the frame's scan over the whole map at `headings`.
  using GlobalSearchFn = std::function<search::SearchResult(const search::HeadingRange& headings)>;

  /// A filter over a map_width x map_height working grid of `mpp` metres per pixel whose tiles
  /// are tile_px a side. Throws ecml::Error as ValidateTrackerOptions does.
  ParticleFilter(const TrackerOptions& options, int map_width, int map_height, int tile_px, double mpp);

  /// One frame: without a belief yet, the global search seeds it (`odometry` ignored); else the
  /// particles move by `odometry` (none: the first frame after a skipped start) and, when
  /// `score` is set, the frame's energies weigh them (no `score`: a frame without a usable scan,
  /// motion only). Throws ecml::Error for a non-finite energy.
  Belief Step(const std::optional<Odometry>& odometry, const ScoreFn& score, const GlobalSearchFn& global);

  /// The supports' heading quantile from the next step on (TrackerOptions::support_heading_quantile;
  /// the drive tracker narrows it once the belief has converged). Throws outside (0, 1].
  void set_support_heading_quantile(double quantile);

  /// The particles as they are after the last Step.
  const std::vector<Particle>& particles() const { return particles_; }
  bool initialized() const { return !particles_.empty(); }

  /// Moves every particle by `odometry` with the motion noise (Step's prediction).
  void Predict(const Odometry& odometry);

 private:
  void Seed(const search::SearchResult& global, std::size_t count);
  /// Weighs the particles by the frame's energies over the supports of their heaviest modes
  /// (`max_modes`; the others' particles weigh 0, *pruned); returns the agreement and counts
  /// the poses scored.
  double Weigh(const ScoreFn& score, std::size_t* poses_scored, bool* pruned);
  void Resample();
  std::vector<std::vector<int>> ModeMembers(std::vector<BeliefMode>* modes) const;
  Belief Summarize() const;
  search::PoseGrid SupportGrid(const std::vector<int>& members) const;

  TrackerOptions options_;
  int width_, height_, tile_px_;
  double mpp_;
  search::PoseGrid whole_;  // every position of the map (for the grid's extent)
  std::vector<Particle> particles_;
  std::mt19937_64 rng_;
  double fast_ = 0, slow_ = 0;
  int agreements_ = 0, low_frames_ = 0, frames_since_reseed_ = 0;
};

/// The odometry between two frames from their OXTS-style velocities: forward and left speed
/// (m/s) and yaw rate (rad/s) averaged over the two frames, times the time between them (s); the
/// turn is uncertain by half the change of the yaw rate over the interval.
Odometry OdometryFromVelocities(double forward_mps0, double left_mps0, double yaw_rate0, double forward_mps1,
                                double left_mps1, double yaw_rate1, double dt_s);

}  // namespace ecml::track
