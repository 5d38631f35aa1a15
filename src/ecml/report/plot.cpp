/// Report charts drawn with OpenCV on a BGR byte canvas, returned as planar RGB floats.
#include "ecml/report/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "ecml/core/error.h"

namespace ecml::report {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickFont = 0.4, kLabelFont = 0.48, kTitleFont = 0.6, kLegendFont = 0.44;
constexpr int kShift = 4;         // sub-pixel bits of OpenCV's drawing calls
constexpr double kSub = 16.0;     // 1 << kShift
constexpr int kMarkerRadius = 3;  // px
const cv::Scalar kWhite(255, 255, 255), kInk(25, 25, 25), kAxisInk(70, 70, 70), kGrid(228, 228, 228),
    kReference(130, 130, 130), kLegendEdge(190, 190, 190);

cv::Scalar Bgr(const std::array<float, 3>& rgb) { return {rgb[2] * 255.0, rgb[1] * 255.0, rgb[0] * 255.0}; }
cv::Scalar SeriesBgr(std::size_t k) { return Bgr(SeriesColour(k)); }
cv::Point Sub(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x * kSub)), static_cast<int>(std::lround(p.y * kSub))};
}

Image ToImage(const cv::Mat& bgr) {
  Image out(3, bgr.rows, bgr.cols);
  for (int y = 0; y < bgr.rows; ++y) {
    const auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < bgr.cols; ++x)
      for (int c = 0; c < 3; ++c) out.at(c, y, x) = static_cast<float>(row[x][2 - c]) / 255.0f;
  }
  return out;
}

/// An image (1 or 3 channels, values clamped to [0, 1], non-finite as 0) as BGR bytes.
cv::Mat ToBgr(const Image& image, std::size_t index) {
  if (image.channels != 1 && image.channels != 3)
    Fail("montage image ", index, " has ", image.channels, " channels (1 or 3)");
  if (image.height <= 0 || image.width <= 0 || image.data.size() != image.Index(image.channels, 0, 0))
    Fail("montage image ", index, " is empty or its data does not match ", image.height, " x ", image.width);
  cv::Mat out(image.height, image.width, CV_8UC3);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < 3; ++c) {
        const float v = image.at(image.channels == 1 ? 0 : c, y, x);
        const float unit = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 0.0f;
        out.at<cv::Vec3b>(y, x)[2 - c] = cv::saturate_cast<uchar>(unit * 255.0f);
      }
  return out;
}

/// `text` placed so that its box's point (ax, ay) (0 = left/top, 1 = right/bottom) lies at (x, y);
/// shrunk (to 0.7 of `scale` at most) and then cut with "..." to fit `max_width`.
void Text(cv::Mat& m, std::string text, double x, double y, double ax, double ay, double scale,
          const cv::Scalar& colour, int max_width = std::numeric_limits<int>::max()) {
  if (text.empty()) return;
  cv::Size size = cv::getTextSize(text, kFont, scale, 1, nullptr);
  if (size.width > max_width) scale = std::max(0.7 * scale, scale * max_width / size.width);
  for (std::string kept = text;
       (size = cv::getTextSize(text, kFont, scale, 1, nullptr)).width > max_width && !kept.empty();) {
    kept.pop_back();
    text = kept + "...";
  }
  const cv::Point origin(static_cast<int>(std::lround(x - ax * size.width)),
                         static_cast<int>(std::lround(y + (1.0 - ay) * size.height)));
  cv::putText(m, text, origin, kFont, scale, colour, 1, cv::LINE_AA);
}

/// `text` turned 90 degrees counter-clockwise, centred in the 20-px-wide column at x0 over rows [y0, y1].
void VerticalText(cv::Mat& m, const std::string& text, int x0, int y0, int y1, double scale) {
  if (text.empty() || y1 <= y0) return;
  cv::Mat strip(20, y1 - y0, CV_8UC3, kWhite), turned;
  Text(strip, text, strip.cols / 2.0, 10, 0.5, 0.5, scale, kInk, strip.cols);
  cv::rotate(strip, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  cv::Mat target = m(cv::Rect(x0, y0, turned.cols, turned.rows));
  cv::min(target, turned, target);
}

/// Clips the segment p-q to the box [x0, x1] x [y0, y1] (Liang-Barsky); false if nothing is left.
bool Clip(cv::Point2d* p, cv::Point2d* q, double x0, double y0, double x1, double y1) {
  const cv::Point2d d = *q - *p;
  const double pk[4] = {-d.x, d.x, -d.y, d.y}, qk[4] = {p->x - x0, x1 - p->x, p->y - y0, y1 - p->y};
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (pk[i] == 0.0) {
      if (qk[i] < 0.0) return false;
      continue;
    }
    const double t = qk[i] / pk[i];
    if (pk[i] < 0.0) t0 = std::max(t0, t); else t1 = std::min(t1, t);
  }
  if (t0 > t1) return false;
  *q = *p + d * t1;
  *p = *p + d * t0;
  return true;
}

struct Tick {
  double value;
  std::string text;  ///< empty: a minor tick
};

/// One axis: the data range [lo, hi] onto pixels p0 -> p1 (p1 < p0 for y), linear or log10.
struct Axis {
  double lo = 0.0, hi = 1.0, p0 = 0.0, p1 = 1.0;
  bool log = false;
  std::vector<Tick> ticks;
  double T(double v) const { return log ? std::log10(v) : v; }
  double Pixel(double v) const { return p0 + (T(v) - T(lo)) / (T(hi) - T(lo)) * (p1 - p0); }
  bool Contains(double v) const { return v >= lo && v <= hi; }
};

/// A tick label with as many decimals as the tick step needs.
std::string TickText(double v, double step) {
  char buf[48];
  const int decimals = step >= 1.0 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  if (std::abs(v) < 1e-12 * step) v = 0.0;
  if (std::abs(v) >= 1e6 || decimals > 6) std::snprintf(buf, sizeof buf, "%g", v);
  else std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::vector<Tick> LinearTicks(double lo, double hi, int target) {
  const std::vector<double> nice = NiceTicks(lo, hi, target);
  const double step = nice[1] - nice[0], eps = 1e-9 * (hi - lo);
  std::vector<Tick> ticks;
  for (double v : nice)
    if (v >= lo - eps && v <= hi + eps) ticks.push_back({v, TickText(v, step)});
  return ticks;
}

/// Decades labelled (every `stride`-th when crowded), 2..9 x 10^k as minor ticks; below two
/// decades 2 and 5 x 10^k are labelled too.
std::vector<Tick> LogTicks(double lo, double hi, int target) {
  const int k0 = static_cast<int>(std::floor(std::log10(lo))), k1 = static_cast<int>(std::ceil(std::log10(hi)));
  const int decades = static_cast<int>(std::floor(std::log10(hi) + 1e-9) - std::ceil(std::log10(lo) - 1e-9)) + 1;
  const int stride = std::max(1, (decades + target - 1) / target);
  std::vector<Tick> ticks;
  for (int k = k0; k <= k1; ++k)
    for (int m = 1; m <= 9; ++m) {
      const double v = m * std::pow(10.0, k);
      if (v < lo * (1 - 1e-9) || v > hi * (1 + 1e-9)) continue;
      const bool labelled = m == 1 ? (k % stride + stride) % stride == 0 : decades < 2 && (m == 2 || m == 5);
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", v);
      ticks.push_back({v, labelled ? buf : ""});
    }
  return ticks;
}

struct Extent {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  bool empty() const { return lo > hi; }
};

double Given(const std::optional<double>& v, const char* name) {
  if (!std::isfinite(*v)) Fail("chart option ", name, " = ", *v, " is not finite");
  return *v;
}

/// The axis range: given ends kept, missing ends from the data, nice-rounded (log: to decades).
std::pair<double, double> Range(Extent data, const std::optional<double>& lo, const std::optional<double>& hi,
                                bool log, int target, const char* axis) {
  const std::string lo_name = std::string(axis) + "_min", hi_name = std::string(axis) + "_max";
  if (data.empty()) data.Add(log ? 1.0 : 0.0), data.Add(log ? 10.0 : 1.0);
  double a = lo ? Given(lo, lo_name.c_str()) : data.lo, b = hi ? Given(hi, hi_name.c_str()) : data.hi;
  if (log && lo && a <= 0) Fail("chart option ", lo_name, " = ", a, " must be > 0 on a log axis");
  if (lo && hi) {
    if (!(a < b)) Fail("chart option ", lo_name, " = ", a, " must be less than ", hi_name, " = ", b);
    return {a, b};
  }
  if (log) {
    if (!lo) a = std::pow(10.0, std::floor(std::log10(a) + 1e-9));
    if (!hi) b = std::pow(10.0, std::ceil(std::log10(b) - 1e-9));
    if (a >= b && lo) b = a * 10.0;
    if (a >= b) a = b / 10.0;
    return {a, b};
  }
  if (lo && b <= a) b = a + std::max(1.0, std::abs(a));
  if (hi && a >= b) a = b - std::max(1.0, std::abs(b));
  const std::vector<double> nice = NiceTicks(a, b, target);
  return {lo ? a : nice.front(), hi ? b : nice.back()};
}

int XTarget(const PlotArea& a) { return std::clamp((a.right - a.left) / 80, 3, 8); }
int YTarget(const PlotArea& a) { return std::clamp((a.bottom - a.top) / 50, 3, 8); }

Axis XAxis(const PlotArea& a, std::pair<double, double> range, bool log) {
  Axis x{range.first, range.second, static_cast<double>(a.left), static_cast<double>(a.right), log, {}};
  x.ticks = log ? LogTicks(x.lo, x.hi, XTarget(a)) : LinearTicks(x.lo, x.hi, XTarget(a));
  return x;
}

Axis YAxis(const PlotArea& a, std::pair<double, double> range) {
  Axis y{range.first, range.second, static_cast<double>(a.bottom), static_cast<double>(a.top), false, {}};
  y.ticks = LinearTicks(y.lo, y.hi, YTarget(a));
  return y;
}

cv::Mat NewCanvas(const ChartOptions& o) { return cv::Mat(o.height, o.width, CV_8UC3, kWhite); }

void DrawGrid(cv::Mat& m, const PlotArea& a, const Axis& x, const Axis& y) {
  for (const Tick& t : x.ticks) {
    const int px = static_cast<int>(std::lround(x.Pixel(t.value)));
    if (!t.text.empty() && px > a.left && px < a.right) cv::line(m, {px, a.top}, {px, a.bottom}, kGrid, 1);
  }
  for (const Tick& t : y.ticks) {
    const int py = static_cast<int>(std::lround(y.Pixel(t.value)));
    if (py > a.top && py < a.bottom) cv::line(m, {a.left, py}, {a.right, py}, kGrid, 1);
  }
}

/// Frame, ticks, tick labels, axis labels and title.
void DrawAxes(cv::Mat& m, const PlotArea& a, const Axis& x, const Axis& y, const ChartOptions& o) {
  cv::rectangle(m, {a.left, a.top}, {a.right, a.bottom}, kAxisInk, 1);
  for (const Tick& t : x.ticks) {
    const int px = static_cast<int>(std::lround(x.Pixel(t.value)));
    cv::line(m, {px, a.bottom}, {px, a.bottom + (t.text.empty() ? 3 : 5)}, kAxisInk, 1);
    Text(m, t.text, px, a.bottom + 9, 0.5, 0.0, kTickFont, kInk, 70);
  }
  const int y_text_x = o.y_label.empty() ? 6 : 28;
  for (const Tick& t : y.ticks) {
    const int py = static_cast<int>(std::lround(y.Pixel(t.value)));
    cv::line(m, {a.left - 5, py}, {a.left, py}, kAxisInk, 1);
    Text(m, t.text, a.left - 8, py, 1.0, 0.5, kTickFont, kInk, std::max(12, a.left - 8 - y_text_x));
  }
  const int cx = (a.left + a.right) / 2, centred_w = 2 * std::min(cx, m.cols - cx) - 8;
  Text(m, o.x_label, cx, a.bottom + 28, 0.5, 0.0, kLabelFont, kInk, centred_w);
  VerticalText(m, o.y_label, 4, a.top, a.bottom, kLabelFont);
  Text(m, o.title, cx, 12, 0.5, 0.0, kTitleFont, kInk, centred_w);
}

/// The polyline through `path` (NaN points break it), clipped to the plot area.
void DrawPath(cv::Mat& m, const PlotArea& a, const std::vector<cv::Point2d>& path, const cv::Scalar& colour,
              int thickness) {
  for (std::size_t i = 1; i < path.size(); ++i) {
    cv::Point2d p = path[i - 1], q = path[i];
    if (!std::isfinite(p.x + p.y + q.x + q.y)) continue;
    if (Clip(&p, &q, a.left, a.top, a.right, a.bottom))
      cv::line(m, Sub(p), Sub(q), colour, thickness, cv::LINE_AA, kShift);
  }
}

void DrawDashed(cv::Mat& m, const std::vector<cv::Point2d>& path, const cv::Scalar& colour) {
  constexpr double kOn = 7.0, kPeriod = 12.0;  // px
  double s = 0.0;                              // arc length at the segment's start
  for (std::size_t i = 1; i < path.size(); ++i) {
    const cv::Point2d a = path[i - 1], d = path[i] - a;
    const double len = std::hypot(d.x, d.y);
    for (double t = 0.0; t < len;) {
      const double phase = std::fmod(s + t, kPeriod);
      const double step = std::max(1e-3, std::min(len - t, phase < kOn ? kOn - phase : kPeriod - phase));
      if (phase < kOn)
        cv::line(m, Sub(a + d * (t / len)), Sub(a + d * ((t + step) / len)), colour, 1, cv::LINE_AA, kShift);
      t += step;
    }
    s += len;
  }
}

/// The dashed y = x line over the part of the range both axes share.
void DrawDiagonal(cv::Mat& m, const Axis& x, const Axis& y) {
  const double lo = std::max(x.lo, y.lo), hi = std::min(x.hi, y.hi);
  if (!(lo < hi)) return;
  std::vector<cv::Point2d> path;
  const int n = x.log ? 64 : 1;
  for (int i = 0; i <= n; ++i) {
    const double v = x.log ? lo * std::pow(hi / lo, static_cast<double>(i) / n) : lo + (hi - lo) * i;
    path.emplace_back(x.Pixel(v), y.Pixel(v));
  }
  DrawDashed(m, path, kReference);
}

void DrawSeries(cv::Mat& m, const PlotArea& a, const Axis& x, const Axis& y, const Series& s,
                const cv::Scalar& colour, const ChartOptions& o) {
  std::vector<cv::Point2d> path;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const bool ok = std::isfinite(s.x[i]) && std::isfinite(s.y[i]);
    path.emplace_back(ok ? x.Pixel(s.x[i]) : nan, ok ? y.Pixel(s.y[i]) : nan);
  }
  if (o.lines) DrawPath(m, a, path, colour, 2);
  if (!o.markers) return;
  for (std::size_t i = 0; i < path.size(); ++i)
    if (std::isfinite(path[i].x + path[i].y) && x.Contains(s.x[i]) && y.Contains(s.y[i]))
      cv::circle(m, Sub(path[i]), kMarkerRadius << kShift, colour, cv::FILLED, cv::LINE_AA, kShift);
}

/// The legend where it hides the least ink (corners first, then edge middles, then the centre):
/// a swatch (a square for bars, else a line and/or dot) and the label in the series colour.
void DrawLegend(cv::Mat& m, const PlotArea& a, const std::vector<Series>& series, bool square, bool line,
                bool dot) {
  constexpr int kRow = 18, kSwatch = 22, kPad = 7, kInset = 8;
  std::vector<std::size_t> shown;
  int text_w = 0;
  for (std::size_t k = 0; k < series.size(); ++k)
    if (!series[k].label.empty()) {
      shown.push_back(k);
      text_w = std::max(text_w, cv::getTextSize(series[k].label, kFont, kLegendFont, 1, nullptr).width);
    }
  if (shown.empty()) return;
  const int max_text = std::max(20, a.right - a.left - 2 * kInset - 3 * kPad - kSwatch);
  text_w = std::min(text_w, max_text);
  const int w = 3 * kPad + kSwatch + text_w;
  const int h = std::min(2 * kPad + kRow * static_cast<int>(shown.size()), a.bottom - a.top - 2 * kInset);
  if (w <= 0 || h <= 0) return;
  const int xs[3] = {a.right - kInset - w, a.left + kInset, (a.left + a.right - w) / 2};
  const int ys[3] = {a.top + kInset, a.bottom - kInset - h, (a.top + a.bottom - h) / 2};
  const int order[9][2] = {{0, 0}, {1, 0}, {0, 1}, {1, 1}, {0, 2}, {1, 2}, {2, 0}, {2, 1}, {2, 2}};  // (x, y)
  cv::Rect best;
  int best_ink = std::numeric_limits<int>::max();
  for (const auto& xy : order) {
    const cv::Rect box = cv::Rect(xs[xy[0]], ys[xy[1]], w, h) & cv::Rect(0, 0, m.cols, m.rows);
    if (box.empty()) continue;
    cv::Mat grey;
    cv::cvtColor(m(box), grey, cv::COLOR_BGR2GRAY);
    const int ink = cv::countNonZero(grey < 200);  // data, not the grid
    if (ink < best_ink) best_ink = ink, best = box;
  }
  if (best.empty()) return;
  cv::Mat roi = m(best);
  cv::addWeighted(roi, 0.15, cv::Mat(roi.size(), roi.type(), kWhite), 0.85, 0.0, roi);
  cv::rectangle(m, best, kLegendEdge, 1);
  for (std::size_t r = 0; r < shown.size(); ++r) {
    const int cy = best.y + kPad + kRow / 2 + kRow * static_cast<int>(r), sx = best.x + kPad;
    if (cy + kRow / 2 > best.y + best.height) break;
    const cv::Scalar colour = SeriesBgr(shown[r]);
    if (square) cv::rectangle(m, {sx + 5, cy - 6}, {sx + kSwatch - 5, cy + 5}, colour, cv::FILLED);
    if (!square && (line || !dot)) cv::line(m, {sx, cy}, {sx + kSwatch, cy}, colour, 2, cv::LINE_AA);
    if (!square && dot) cv::circle(m, {sx + kSwatch / 2, cy}, kMarkerRadius, colour, cv::FILLED, cv::LINE_AA);
    Text(m, series[shown[r]].label, sx + kSwatch + kPad, cy, 0.0, 0.5, kLegendFont, colour, text_w);
  }
}

void CheckSeries(const std::vector<Series>& series, bool log_x, bool need_x) {
  if (series.empty()) Fail("chart has no series to draw");
  for (const Series& s : series) {
    if (need_x && s.x.size() != s.y.size())
      Fail("series '", s.label, "' has ", s.x.size(), " x values but ", s.y.size(), " y values");
    if (log_x)
      for (double v : s.x)
        if (std::isfinite(v) && v <= 0)
          Fail("series '", s.label, "' has x = ", v, " on a log x axis (x must be > 0)");
  }
}

/// The share of each series' finite samples in each bin (series x bins).
std::vector<std::vector<double>> Shares(const std::vector<Series>& series, double lo, double hi, double w) {
  std::vector<std::vector<double>> shares;
  for (const Series& s : series) {
    const std::vector<int> counts = HistogramCounts(s.y, lo, hi, w);
    const auto finite =
        static_cast<double>(std::count_if(s.y.begin(), s.y.end(), [](double v) { return std::isfinite(v); }));
    std::vector<double>& share = shares.emplace_back(counts.size(), 0.0);
    for (std::size_t i = 0; i < counts.size() && finite > 0; ++i) share[i] = counts[i] / finite;
  }
  return shares;
}

void DrawBars(cv::Mat& m, const PlotArea& a, const Axis& x, const Axis& y, double w,
              const std::vector<std::vector<double>>& shares) {
  const double group = 0.8, n_series = static_cast<double>(shares.size());
  for (std::size_t s = 0; s < shares.size(); ++s)
    for (std::size_t i = 0; i < shares[s].size(); ++i) {
      if (!(shares[s][i] > 0.0) || shares[s][i] < y.lo) continue;
      const double e0 = x.Pixel(x.lo + i * w), e1 = x.Pixel(x.lo + (i + 1) * w);
      const double g0 = e0 + (e1 - e0) * (1.0 - group) / 2.0, gw = (e1 - e0) * group / n_series;
      const int left = static_cast<int>(std::lround(g0 + s * gw));
      const int right = std::max(left, static_cast<int>(std::lround(g0 + (s + 1) * gw)) - 1);
      const int top = std::clamp(static_cast<int>(std::lround(y.Pixel(shares[s][i]))), a.top, a.bottom - 1);
      cv::rectangle(m, {left, top}, {right, a.bottom}, SeriesBgr(s), cv::FILLED);
    }
}

void DrawSteps(cv::Mat& m, const PlotArea& a, const Axis& x, const Axis& y, double w,
               const std::vector<std::vector<double>>& shares) {
  for (std::size_t s = 0; s < shares.size(); ++s) {
    std::vector<cv::Point2d> path{{x.Pixel(x.lo), y.Pixel(y.lo)}};
    for (std::size_t i = 0; i < shares[s].size(); ++i) {
      const double py = y.Pixel(std::max(y.lo, shares[s][i]));
      path.emplace_back(x.Pixel(x.lo + i * w), py);
      path.emplace_back(x.Pixel(x.lo + (i + 1) * w), py);
    }
    path.emplace_back(x.Pixel(x.hi), y.Pixel(y.lo));
    DrawPath(m, a, path, SeriesBgr(s), 2);
  }
}

}  // namespace

PlotArea ChartArea(const ChartOptions& o) {
  if (o.width < 100 || o.height < 100) Fail("chart size ", o.width, " x ", o.height, " px is below 100 x 100");
  // Margins for tick labels, axis labels and title; small charts shrink them to keep 40 % for the plot.
  const double left = 66 + (o.y_label.empty() ? 0 : 22), right = 22;
  const double top = o.title.empty() ? 14 : 36, bottom = o.x_label.empty() ? 26 : 50;
  const double fx = std::min(1.0, 0.6 * o.width / (left + right));
  const double fy = std::min(1.0, 0.6 * o.height / (top + bottom));
  PlotArea a;
  a.left = static_cast<int>(left * fx);
  a.right = o.width - 1 - static_cast<int>(right * fx);
  a.top = static_cast<int>(top * fy);
  a.bottom = o.height - 1 - static_cast<int>(bottom * fy);
  return a;
}

std::array<float, 3> SeriesColour(std::size_t k) {
  static const std::array<std::array<float, 3>, 10> kPalette{{
      {0.122f, 0.467f, 0.706f}, {1.000f, 0.498f, 0.055f}, {0.173f, 0.627f, 0.173f}, {0.839f, 0.153f, 0.157f},
      {0.580f, 0.404f, 0.741f}, {0.549f, 0.337f, 0.294f}, {0.890f, 0.467f, 0.761f}, {0.498f, 0.498f, 0.498f},
      {0.737f, 0.741f, 0.133f}, {0.090f, 0.745f, 0.812f}}};  // matplotlib's tab10
  return kPalette[k % kPalette.size()];
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) Fail("tick range [", lo, ", ", hi, "] is not finite");
  if (hi < lo) Fail("tick range [", lo, ", ", hi, "] is reversed");
  if (target < 2) Fail("tick target ", target, " must be at least 2");
  if (hi == lo) {
    const double pad = lo == 0.0 ? 1.0 : std::abs(lo) * 0.1;
    lo -= pad, hi += pad;
  }
  const double raw = (hi - lo) / (target - 1);
  if (!std::isfinite(raw) || raw <= 0.0) Fail("tick range [", lo, ", ", hi, "] is too wide or too narrow");
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10.0 * mag;
  for (double f : {1.0, 2.0, 5.0})
    if (raw <= f * mag * (1.0 + 1e-9)) {
      step = f * mag;
      break;
    }
  const double first = std::floor(lo / step + 1e-9), last = std::ceil(hi / step - 1e-9);
  const long n = std::lround(last - first);
  ECML_CHECK(n >= 1 && n <= 4 * target + 4, "tick count ", n, " for [", lo, ", ", hi, "]");
  std::vector<double> ticks;
  for (long i = 0; i <= n; ++i) {
    const double k = first + static_cast<double>(i);
    ticks.push_back(k == 0.0 ? 0.0 : k * step);
  }
  return ticks;
}

std::vector<int> HistogramCounts(const std::vector<double>& samples, double lo, double hi, double bin_width) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(lo < hi))
    Fail("histogram range [", lo, ", ", hi, "] must be finite with lo < hi");
  if (!std::isfinite(bin_width) || !(bin_width > 0.0)) Fail("histogram bin width ", bin_width, " must be positive");
  const double bins = std::ceil((hi - lo) / bin_width - 1e-9);
  if (bins > 1e6) Fail("histogram of [", lo, ", ", hi, "] in bins of ", bin_width, " has over a million bins");
  std::vector<int> counts(static_cast<std::size_t>(std::max(1.0, bins)), 0);
  const double last = static_cast<double>(counts.size() - 1);
  for (double v : samples)
    if (std::isfinite(v))  // boundaries matched to 1e-9 of a bin, so 0.3 falls in [0.3, 0.4)
      ++counts[static_cast<std::size_t>(std::clamp(std::floor((v - lo) / bin_width + 1e-9), 0.0, last))];
  return counts;
}

Image LineChart(const std::vector<Series>& series, const ChartOptions& options) {
  CheckSeries(series, options.log_x, true);
  const PlotArea area = ChartArea(options);
  Extent xs, ys;
  for (const Series& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i])) xs.Add(s.x[i]), ys.Add(s.y[i]);
  const Axis x = XAxis(area, Range(xs, options.x_min, options.x_max, options.log_x, XTarget(area), "x"), options.log_x);
  const Axis y = YAxis(area, Range(ys, options.y_min, options.y_max, false, YTarget(area), "y"));
  cv::Mat canvas = NewCanvas(options);
  DrawGrid(canvas, area, x, y);
  if (options.diagonal) DrawDiagonal(canvas, x, y);
  for (std::size_t k = 0; k < series.size(); ++k)
    DrawSeries(canvas, area, x, y, series[k], SeriesBgr(k), options);
  DrawLegend(canvas, area, series, false, options.lines, options.markers);
  DrawAxes(canvas, area, x, y, options);
  return ToImage(canvas);
}

Image HistogramChart(const std::vector<Series>& series, double bin_width, const ChartOptions& options) {
  CheckSeries(series, false, false);
  if (options.log_x) Fail("histogram charts have no log x axis (log_x is set)");
  if (!std::isfinite(bin_width) || !(bin_width > 0.0)) Fail("histogram bin width ", bin_width, " must be positive");
  const PlotArea area = ChartArea(options);
  const double lo = options.x_min ? Given(options.x_min, "x_min") : 0.0;
  Extent samples;
  for (const Series& s : series)
    for (double v : s.y) samples.Add(v);
  const double data_bins = samples.empty() ? 1.0 : std::ceil((samples.hi - lo) / bin_width - 1e-9);
  const double hi = options.x_max ? Given(options.x_max, "x_max") : lo + bin_width * std::max(1.0, data_bins);
  if (!(lo < hi)) Fail("chart option x_min = ", lo, " must be less than x_max = ", hi);
  const std::vector<std::vector<double>> shares = Shares(series, lo, hi, bin_width);
  const std::size_t bins = shares.front().size();
  if (bins > static_cast<std::size_t>(area.right - area.left))
    Fail("histogram bin width ", bin_width, " gives ", bins, " bins, more than the plot's ", area.right - area.left,
         " px");
  Extent top;
  top.Add(0.0);
  for (const auto& s : shares) top.Add(*std::max_element(s.begin(), s.end()));
  const std::optional<double> y_min = options.y_min ? options.y_min : std::optional<double>(0.0);
  const Axis x = XAxis(area, {lo, lo + bin_width * static_cast<double>(bins)}, false);
  const Axis y = YAxis(area, Range(top, y_min, options.y_max, false, YTarget(area), "y"));
  cv::Mat canvas = NewCanvas(options);
  DrawGrid(canvas, area, x, y);
  if (series.size() > 3) DrawSteps(canvas, area, x, y, bin_width, shares);
  else DrawBars(canvas, area, x, y, bin_width, shares);
  DrawLegend(canvas, area, series, series.size() <= 3, true, false);
  DrawAxes(canvas, area, x, y, options);
  return ToImage(canvas);
}

Image Montage(const std::vector<Image>& images, const std::vector<std::string>& captions, int columns,
              int cell_px) {
  constexpr int kGap = 8, kStrip = 22;
  if (images.empty()) Fail("montage has no images");
  if (!captions.empty() && captions.size() != images.size())
    Fail("montage has ", images.size(), " images but ", captions.size(), " captions");
  if (columns < 1) Fail("montage needs at least one column, got ", columns);
  if (cell_px < 16 || cell_px > 4096) Fail("montage cell size ", cell_px, " px is outside 16..4096");
  const int n = static_cast<int>(images.size()), cols = std::min(columns, n), rows = (n + cols - 1) / cols;
  const bool captioned =
      std::any_of(captions.begin(), captions.end(), [](const std::string& c) { return !c.empty(); });
  const int strip = captioned ? kStrip : 0;
  cv::Mat canvas(rows * (cell_px + strip + kGap) + kGap, cols * (cell_px + kGap) + kGap, CV_8UC3, kWhite);
  for (int i = 0; i < n; ++i) {
    const cv::Mat tile = ToBgr(images[static_cast<std::size_t>(i)], static_cast<std::size_t>(i));
    const double scale = std::min(static_cast<double>(cell_px) / tile.cols, static_cast<double>(cell_px) / tile.rows);
    const cv::Size size(std::clamp(static_cast<int>(std::lround(tile.cols * scale)), 1, cell_px),
                        std::clamp(static_cast<int>(std::lround(tile.rows * scale)), 1, cell_px));
    const int x0 = kGap + (i % cols) * (cell_px + kGap), y0 = kGap + (i / cols) * (cell_px + strip + kGap);
    cv::Mat cell =
        canvas(cv::Rect(x0 + (cell_px - size.width) / 2, y0 + (cell_px - size.height) / 2, size.width, size.height));
    cv::resize(tile, cell, size, 0, 0, scale < 1.0 ? cv::INTER_AREA : cv::INTER_NEAREST);
    if (captioned)
      Text(canvas, captions[static_cast<std::size_t>(i)], x0 + cell_px / 2.0, y0 + cell_px + strip / 2.0, 0.5, 0.5,
           kLabelFont, kInk, cell_px);
  }
  return ToImage(canvas);
}

Image MapFigureWithKey(const Image& figure, const MapFigureKey& key) {
  if (figure.channels != 3 || figure.width < 1 || figure.height < 1) Fail("map figure: 3 x H x W expected");
  const int scale = std::max(1, (std::max(1, key.min_side_px) + std::max(figure.width, figure.height) - 1) /
                                    std::max(figure.width, figure.height));
  const int w = figure.width * scale, h = figure.height * scale;
  const int width = std::max(w, 360);
  const int strip = 28 + (key.entries.empty() ? 0 : 24) + (key.colour_bar.empty() ? 0 : 34);
  cv::Mat m(h + strip, width, CV_8UC3, kWhite);
  const cv::Mat map = ToBgr(figure, 0);
  cv::Mat big;
  cv::resize(map, big, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  big.copyTo(m(cv::Rect(0, 0, w, h)));
  int y = h + 8;
  // Scale bar: a nice length near a quarter of the figure's width.
  if (key.mpp > 0) {
    const double quarter = figure.width * key.mpp / 4.0;  // the bar: 1, 2 or 5 x 10^k m, at most this
    const double mag = std::pow(10.0, std::floor(std::log10(quarter)));
    double bar = mag;
    for (double f : {2.0, 5.0})
      if (f * mag <= quarter * (1.0 + 1e-9)) bar = f * mag;
    const int px = std::max(1, static_cast<int>(std::lround(bar / key.mpp * scale)));
    cv::rectangle(m, cv::Rect(8, y + 4, px, 6), kInk, cv::FILLED);
    std::ostringstream label;
    label << (bar >= 1000 ? bar / 1000 : bar) << (bar >= 1000 ? " km" : " m");
    Text(m, label.str(), 8 + px + 8, y + 7, 0, 0.5, kLegendFont, kInk);
    Text(m, "north up", width - 8, y + 7, 1, 0.5, kLegendFont, kAxisInk);
    y += 20;
  }
  if (!key.entries.empty()) {
    int x = 8;
    for (const auto& [colour, label] : key.entries) {
      cv::rectangle(m, cv::Rect(x, y + 2, 14, 14), Bgr(colour), cv::FILLED);
      cv::rectangle(m, cv::Rect(x, y + 2, 14, 14), kLegendEdge, 1);
      const int tw = cv::getTextSize(label, kFont, kLegendFont, 1, nullptr).width;
      Text(m, label, x + 20, y + 9, 0, 0.5, kLegendFont, kInk);
      x += 20 + tw + 16;
    }
    y += 24;
  }
  if (!key.colour_bar.empty()) {
    const int x0 = 8, x1 = width - 8, n = static_cast<int>(key.colour_bar.size());
    for (int x = x0; x < x1; ++x) {
      const int k = std::min(n - 1, (x - x0) * n / std::max(1, x1 - x0));
      cv::line(m, cv::Point(x, y), cv::Point(x, y + 10), Bgr(key.colour_bar[static_cast<std::size_t>(k)]));
    }
    cv::rectangle(m, cv::Rect(x0, y, x1 - x0, 11), kLegendEdge, 1);
    Text(m, key.colour_bar_left, x0, y + 14, 0, 0, kTickFont, kInk);
    Text(m, key.colour_bar_right, x1, y + 14, 1, 0, kTickFont, kInk);
  }
  return ToImage(m);
}

}  // namespace ecml::report
