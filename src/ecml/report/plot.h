#pragma once
/// Charts for the evaluation report, drawn like a paper's figures: line/scatter charts,
/// histograms and image montages, each an RGB image (3 x H x W in [0, 1]).
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ecml/core/image.h"

namespace ecml::report {

/// One named data set.
struct Series {
  std::string label;
  std::vector<double> x, y;
};

/// How a chart looks: its texts, size, axis ranges and what to draw.
struct ChartOptions {
  std::string title, x_label, y_label;
  int width = 640, height = 420;                     ///< pixels, at least 100 each
  std::optional<double> x_min, x_max, y_min, y_max;  ///< axis range; none: from the data (nice-rounded)
  bool lines = true;                                 ///< connect points of a series
  bool markers = true;                               ///< a dot at each point
  bool diagonal = false;                             ///< a dashed y = x line (reliability diagrams)
  bool log_x = false;                                ///< logarithmic x axis (time axes); x must be > 0
};

/// The axes' box of a chart in pixels: the x range maps linearly (or by log10) onto columns
/// [left, right], the y range onto rows [bottom, top]. It depends only on the options (size,
/// which texts are set), so charts with equal options line up in a report.
struct PlotArea {
  int left = 0, top = 0, right = 0, bottom = 0;
};

/// The plot area that LineChart and HistogramChart use for `options` (margins shrink on charts
/// under about 150 x 150 px, which are thumbnails rather than figures). Fails below 100 x 100 px.
PlotArea ChartArea(const ChartOptions& options);

/// Colour of the k-th series (a fixed 10-colour palette, RGB in [0,1]).
std::array<float, 3> SeriesColour(std::size_t k);

/// "Nice" tick values covering [lo, hi] (1, 2, 5 x 10^k steps), about `target` of them.
std::vector<double> NiceTicks(double lo, double hi, int target = 6);

/// Counts of `samples` in bins [lo + i*w, lo + (i+1)*w) for i in 0..n-1 with n = ceil((hi-lo)/w);
/// values >= hi go in the last bin, values < lo in the first; non-finite values are ignored.
/// Bin edges are matched to within 1e-9 of a bin, so 0.3 falls in [0.3, 0.4) despite rounding.
std::vector<int> HistogramCounts(const std::vector<double>& samples, double lo, double hi, double bin_width);

/// Line/scatter chart of the series with axes, ticks, tick labels, axis labels, title and a legend
/// (labels in series colours; series with an empty label are left out of it). 3 x height x width.
/// Points with a non-finite coordinate are skipped (and break the line); data outside a given
/// range is clipped. The legend goes where it hides the least data.
Image LineChart(const std::vector<Series>& series, const ChartOptions& options);

/// Histograms of each series' `y` values (x is ignored) over common bins of `bin_width` from
/// options.x_min (default 0) to options.x_max (default: max sample, rounded up to a bin), counted as
/// HistogramCounts does: drawn as grouped bars side by side per bin (or as step outlines when there
/// are more than 3 series), y = share of that series' finite samples (0..1) in the bin; the y axis
/// runs from options.y_min (default 0) to options.y_max (default: the largest share, nice-rounded);
/// legend as in LineChart. log_x is refused.
Image HistogramChart(const std::vector<Series>& series, double bin_width, const ChartOptions& options);

/// A montage: the images (each 1 or 3 channels, any size; 1-channel drawn grey; values clamped to
/// [0, 1]) scaled to cell_px x cell_px (keeping aspect ratio, letterboxed on white), `columns` per
/// row, each with its caption (may be empty) drawn under it; white background. 3 x H x W.
/// `captions` is empty or one per image; cell_px in 16..4096. Layout: an 8-px gap around every
/// cell and, when any caption is set, a 22-px caption strip under each cell, so
/// W = c * (cell_px + 8) + 8 and H = rows * (cell_px + strip + 8) + 8 with c = min(columns, images).
Image Montage(const std::vector<Image>& images, const std::vector<std::string>& captions, int columns,
              int cell_px = 192);

/// What a map figure's key shows beneath it (MapFigureWithKey).
struct MapFigureKey {
  double mpp = 0;  ///< metres per pixel of the figure as given; 0: no scale bar
  /// Swatches and their labels, in order ("estimate", "truth", ...).
  std::vector<std::pair<std::array<float, 3>, std::string>> entries;
  std::vector<std::array<float, 3>> colour_bar;   ///< its colours left to right; empty: no colour bar
  std::string colour_bar_left, colour_bar_right;  ///< what its ends mean
  int min_side_px = 512;  ///< the figure is scaled up by a whole factor to at least this wide or high
};

/// `figure` (3 x H x W) scaled up by a whole factor (nearest pixel) to at least min_side_px on its
/// longer side, with a key strip beneath: a scale bar in metres, the swatches and the colour bar.
Image MapFigureWithKey(const Image& figure, const MapFigureKey& key);

}  // namespace ecml::report
