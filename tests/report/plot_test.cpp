#include "ecml/report/plot.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "ecml/core/error.h"

namespace ecml::report {
namespace {

using Rgb = std::array<float, 3>;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

bool Near(const Image& im, int x, int y, const Rgb& c, float tol = 0.06f) {
  for (int k = 0; k < 3; ++k)
    if (std::abs(im.at(k, y, x) - c[static_cast<std::size_t>(k)]) > tol) return false;
  return true;
}

/// The first row in [y0, y1] of column x that has colour c, or -1.
int TopmostRow(const Image& im, int x, const Rgb& c, int y0, int y1) {
  for (int y = y0; y <= y1; ++y)
    if (Near(im, x, y, c)) return y;
  return -1;
}

int CountColour(const Image& im, const Rgb& c) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) n += Near(im, x, y, c);
  return n;
}

Series Horizontal(double y, int n = 11) {
  Series s;
  for (int i = 0; i < n; ++i) s.x.push_back(i), s.y.push_back(y);
  return s;
}

ChartOptions ZeroToTen() {
  ChartOptions o;
  o.x_min = 0, o.x_max = 10, o.y_min = 0, o.y_max = 10;
  o.markers = false;
  return o;
}

TEST(PlotTicks, ZeroTo43InStepsOfTen) {
  EXPECT_EQ(NiceTicks(0, 43), (std::vector<double>{0, 10, 20, 30, 40, 50}));
}

TEST(PlotTicks, ZeroToOneInFifths) {
  const std::vector<double> t = NiceTicks(0, 1);
  ASSERT_EQ(t.size(), 6u);
  for (std::size_t i = 0; i < t.size(); ++i) EXPECT_NEAR(t[i], 0.2 * static_cast<double>(i), 1e-12);
}

TEST(PlotTicks, NegativeRangeInStepsOfFive) {
  EXPECT_EQ(NiceTicks(-3.7, 12.2), (std::vector<double>{-5, 0, 5, 10, 15}));
}

TEST(PlotTicks, RandomRangesAreCoveredWithOneTwoFiveSteps) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> centre(-1e3, 1e3), exponent(-3, 4);
  for (int trial = 0; trial < 300; ++trial) {
    const double lo = centre(rng), hi = lo + std::pow(10.0, exponent(rng));
    const std::vector<double> t = NiceTicks(lo, hi, 6);
    ASSERT_GE(t.size(), 3u) << lo << " " << hi;
    ASSERT_LE(t.size(), 8u) << lo << " " << hi;
    const double step = t[1] - t[0];
    EXPECT_LE(t.front(), lo + 1e-9 * step);
    EXPECT_GE(t.back(), hi - 1e-9 * step);
    for (std::size_t i = 1; i < t.size(); ++i) EXPECT_NEAR(t[i] - t[i - 1], step, 1e-6 * step);
    const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    EXPECT_TRUE(std::abs(mantissa - 1) < 1e-6 || std::abs(mantissa - 2) < 1e-6 || std::abs(mantissa - 5) < 1e-6)
        << "step " << step;
  }
}

TEST(PlotTicks, AnEmptyRangeIsWidened) {
  const std::vector<double> t = NiceTicks(3, 3);
  ASSERT_GE(t.size(), 2u);
  EXPECT_LT(t.front(), 3.0);
  EXPECT_GT(t.back(), 3.0);
}

TEST(PlotTicks, RejectsBadRanges) {
  EXPECT_THROW(NiceTicks(kNan, 1), Error);
  EXPECT_THROW(NiceTicks(0, kInf), Error);
  EXPECT_THROW(NiceTicks(2, 1), Error);
  EXPECT_THROW(NiceTicks(0, 1, 1), Error);
}

TEST(PlotHistogram, CountsHandMadeDataWithOutliersAndNan) {
  // Bins [0,1) [1,2) [2,3): below lo -> first, at or above hi -> last, non-finite ignored.
  const std::vector<double> samples{0, 0.5, 0.99, -1, 1, 2.5, 3, 7, kNan, kInf, -kInf};
  EXPECT_EQ(HistogramCounts(samples, 0, 3, 1), (std::vector<int>{4, 1, 3}));
}

TEST(PlotHistogram, PartialLastBinAndExactBoundaries) {
  // ceil(1 / 0.3) = 4 bins; 0.3 and 0.6 sit on bin boundaries.
  EXPECT_EQ(HistogramCounts({0.0, 0.3, 0.6, 0.95, 1.0}, 0, 1, 0.3), (std::vector<int>{1, 1, 1, 2}));
  EXPECT_EQ(HistogramCounts({}, 0, 1, 0.25), (std::vector<int>{0, 0, 0, 0}));
  // 0.3 / 0.1 is 2.9999999999999996 in doubles; 0.3 still belongs to [0.3, 0.4).
  EXPECT_EQ(HistogramCounts({0.3, 0.7}, 0, 1, 0.1), (std::vector<int>{0, 0, 0, 1, 0, 0, 0, 1, 0, 0}));
}

TEST(PlotHistogram, RejectsBadBins) {
  EXPECT_THROW(HistogramCounts({1}, 0, 1, 0), Error);
  EXPECT_THROW(HistogramCounts({1}, 0, 1, -0.5), Error);
  EXPECT_THROW(HistogramCounts({1}, 0, 1, kNan), Error);
  EXPECT_THROW(HistogramCounts({1}, 1, 1, 0.1), Error);
  EXPECT_THROW(HistogramCounts({1}, 0, kInf, 0.1), Error);
}

TEST(PlotColours, TenDistinctColoursThatRepeat) {
  std::set<Rgb> seen;
  for (std::size_t k = 0; k < 10; ++k) {
    const Rgb c = SeriesColour(k);
    for (float v : c) EXPECT_TRUE(v >= 0.0f && v <= 1.0f);
    seen.insert(c);
  }
  EXPECT_EQ(seen.size(), 10u);
  EXPECT_EQ(SeriesColour(13), SeriesColour(3));
}

TEST(PlotLineChart, HasTheRequestedSizeAndValuesInUnitRange) {
  ChartOptions o;
  o.title = "recall", o.x_label = "threshold [m]", o.y_label = "recall";
  o.width = 500, o.height = 300;
  Series s{"model", {1, 2, 3, 4}, {0.2, 0.5, 0.7, 0.8}};
  const Image im = LineChart({s}, o);
  EXPECT_EQ(im.channels, 3);
  EXPECT_EQ(im.height, 300);
  EXPECT_EQ(im.width, 500);
  int dark = 0;
  for (float v : im.data) {
    ASSERT_TRUE(v >= 0.0f && v <= 1.0f) << v;
    dark += v < 0.5f;
  }
  EXPECT_GT(dark, 100);  // axes, text and data were drawn
}

TEST(PlotLineChart, HorizontalSeriesPaintsItsRow) {
  const ChartOptions o = ZeroToTen();
  const PlotArea a = ChartArea(o);
  for (double level : {2.5, 5.0, 7.5}) {
    const Image im = LineChart({Horizontal(level)}, o);
    const int expected = static_cast<int>(std::lround(a.bottom - level / 10.0 * (a.bottom - a.top)));
    for (double f : {0.25, 0.5, 0.75}) {
      const int x = static_cast<int>(std::lround(a.left + f * (a.right - a.left)));
      const int row = TopmostRow(im, x, SeriesColour(0), a.top, a.bottom);
      ASSERT_GE(row, 0) << "level " << level << " column " << x;
      EXPECT_NEAR(row, expected, 2) << "level " << level;
    }
  }
}

TEST(PlotLineChart, SecondSeriesTakesTheSecondColour) {
  const ChartOptions o = ZeroToTen();
  const PlotArea a = ChartArea(o);
  const Image im = LineChart({Horizontal(2), Horizontal(8)}, o);
  const int x = (a.left + a.right) / 2;
  const int row0 = TopmostRow(im, x, SeriesColour(0), a.top, a.bottom);
  const int row1 = TopmostRow(im, x, SeriesColour(1), a.top, a.bottom);
  ASSERT_GE(row0, 0);
  ASSERT_GE(row1, 0);
  EXPECT_GT(row0, row1);  // y = 2 is drawn below y = 8
}

TEST(PlotLineChart, ClipsDataOutsideTheGivenRange) {
  // Unclipped, these would land in the margins: below the x axis, right of the plot.
  const Series below = Horizontal(-0.5), right{"", {10.2, 10.3}, {1, 9}};
  for (bool markers : {false, true}) {
    ChartOptions o = ZeroToTen();
    o.markers = markers;
    EXPECT_EQ(CountColour(LineChart({below}, o), SeriesColour(0)), 0);
    EXPECT_EQ(CountColour(LineChart({right}, o), SeriesColour(0)), 0);
    EXPECT_GT(CountColour(LineChart({Horizontal(5)}, o), SeriesColour(0)), 100);
  }
}

TEST(PlotLineChart, SkipsNonFiniteValues) {
  Series s{"gappy", {0, 1, 2, kNan, 4, 5, kInf}, {0, kNan, 2, 3, 4, 5, 6}};
  ChartOptions o;
  Image im;
  ASSERT_NO_THROW(im = LineChart({s}, o));
  for (float v : im.data) ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
  EXPECT_GT(CountColour(im, SeriesColour(0)), 20);  // the finite points (and the legend) are drawn
  ASSERT_NO_THROW(LineChart({Series{"only nan", {kNan}, {kNan}}}, o));
}

TEST(PlotLineChart, LogAxisSpacesDecadesEvenly) {
  ChartOptions o;
  o.log_x = true, o.lines = false, o.x_min = 1, o.x_max = 1000, o.y_min = 0, o.y_max = 10;
  const PlotArea a = ChartArea(o);
  const Image im = LineChart({Series{"", {10, 100}, {5, 5}}}, o);
  const int row = (a.top + a.bottom) / 2;
  double sum[2] = {0, 0};
  int n[2] = {0, 0};
  for (int x = a.left; x <= a.right; ++x)
    if (Near(im, x, row, SeriesColour(0))) {
      const int half = x < (a.left + a.right) / 2 ? 0 : 1;
      sum[half] += x, ++n[half];
    }
  ASSERT_GT(n[0], 0);
  ASSERT_GT(n[1], 0);
  EXPECT_NEAR(sum[0] / n[0], a.left + (a.right - a.left) / 3.0, 1.5);        // x = 10
  EXPECT_NEAR(sum[1] / n[1], a.left + 2.0 * (a.right - a.left) / 3.0, 1.5);  // x = 100
}

TEST(PlotLineChart, RejectsBadInput) {
  ChartOptions o;
  EXPECT_THROW(LineChart({}, o), Error);
  EXPECT_THROW(LineChart({Series{"a", {1, 2}, {1}}}, o), Error);
  ChartOptions narrow = o;
  narrow.width = 99;
  EXPECT_THROW(LineChart({Horizontal(1)}, narrow), Error);
  ChartOptions log = o;
  log.log_x = true;
  EXPECT_THROW(LineChart({Horizontal(1)}, log), Error);  // x = 0 on a log axis
  ChartOptions reversed = o;
  reversed.x_min = 5, reversed.x_max = 1;
  EXPECT_THROW(LineChart({Horizontal(1)}, reversed), Error);
  ChartOptions nan_range = o;
  nan_range.y_max = kNan;
  EXPECT_THROW(LineChart({Horizontal(1)}, nan_range), Error);
}

TEST(PlotHistogramChart, TallestBarRisesAboveAnEmptyBin) {
  // Bins of 1 from 0 to 6: shares 1/8, 0, 6/8, 0, 0, 1/8.
  Series s{"", {}, {0.5, 2.5, 2.5, 2.5, 2.2, 2.7, 2.9, 5.5}};
  ChartOptions o;
  o.y_max = 1.0;
  const PlotArea a = ChartArea(o);
  const Image im = HistogramChart({s}, 1.0, o);
  const auto bin_centre = [&](int i) {
    return static_cast<int>(std::lround(a.left + (i + 0.5) / 6.0 * (a.right - a.left)));
  };
  const int tall = TopmostRow(im, bin_centre(2), SeriesColour(0), a.top, a.bottom);
  const int small = TopmostRow(im, bin_centre(0), SeriesColour(0), a.top, a.bottom);
  const int empty = TopmostRow(im, bin_centre(3), SeriesColour(0), a.top, a.bottom);
  ASSERT_GE(tall, 0);
  ASSERT_GE(small, 0);
  EXPECT_EQ(empty, -1);
  EXPECT_LT(tall, small);
  EXPECT_NEAR(tall, a.bottom - 0.75 * (a.bottom - a.top), 2);
  EXPECT_NEAR(small, a.bottom - 0.125 * (a.bottom - a.top), 2);
}

TEST(PlotHistogramChart, GroupsBarsSideBySide) {
  Series first{"first", {}, {0.5, 0.5}}, second{"second", {}, {0.5, 1.5}};
  ChartOptions o;
  o.x_min = 0, o.x_max = 2, o.y_max = 1.0;
  const PlotArea a = ChartArea(o);
  const Image im = HistogramChart({first, second}, 1.0, o);
  const double bin = (a.right - a.left) / 2.0;
  const int row = a.bottom - 10;
  EXPECT_TRUE(Near(im, static_cast<int>(a.left + 0.3 * bin), row, SeriesColour(0)));
  EXPECT_TRUE(Near(im, static_cast<int>(a.left + 0.7 * bin), row, SeriesColour(1)));
  // The first series fills its bin 0 bar to the top (share 1), the second only half way.
  EXPECT_NEAR(TopmostRow(im, static_cast<int>(a.left + 0.3 * bin), SeriesColour(0), a.top, a.bottom), a.top, 2);
  EXPECT_NEAR(TopmostRow(im, static_cast<int>(a.left + 0.7 * bin), SeriesColour(1), a.top, a.bottom),
              (a.top + a.bottom) / 2.0, 2);
}

TEST(PlotHistogramChart, ManySeriesAreDrawnAsStepOutlines) {
  std::vector<Series> series(4, Series{"", {}, {0.5, 0.5, 0.5, 0.5}});
  ChartOptions o;
  o.x_min = 0, o.x_max = 2, o.y_max = 1.0;
  const PlotArea a = ChartArea(o);
  const Image im = HistogramChart(series, 1.0, o);
  const int x = static_cast<int>(a.left + 0.25 * (a.right - a.left));
  const Rgb last = SeriesColour(3);
  EXPECT_NEAR(TopmostRow(im, x, last, a.top, a.bottom), a.top, 2);  // the outline's top at share 1
  EXPECT_FALSE(Near(im, x, (a.top + a.bottom) / 2, last));         // hollow inside
}

TEST(PlotHistogramChart, RejectsBadInput) {
  ChartOptions o;
  const Series s{"a", {}, {1, 2, 3}};
  EXPECT_THROW(HistogramChart({}, 1.0, o), Error);
  EXPECT_THROW(HistogramChart({s}, 0.0, o), Error);
  EXPECT_THROW(HistogramChart({s}, 1e-6, o), Error);  // more bins than pixels
  ChartOptions log = o;
  log.log_x = true;
  EXPECT_THROW(HistogramChart({s}, 1.0, log), Error);
  ChartOptions reversed = o;
  reversed.x_min = 4, reversed.x_max = 2;
  EXPECT_THROW(HistogramChart({s}, 1.0, reversed), Error);
  EXPECT_NO_THROW(HistogramChart({Series{"nan only", {}, {kNan}}}, 1.0, o));
}

TEST(PlotMontage, FiveImagesInThreeColumns) {
  const std::vector<Image> images(5, Image(3, 30, 40, 0.5f));
  const Image plain = Montage(images, {}, 3, 64);
  EXPECT_EQ(plain.channels, 3);
  EXPECT_EQ(plain.width, 3 * (64 + 8) + 8);
  EXPECT_EQ(plain.height, 2 * (64 + 8) + 8);
  const Image captioned = Montage(images, {"a", "", "c", "d", "e"}, 3, 64);
  EXPECT_EQ(captioned.width, 3 * (64 + 8) + 8);
  EXPECT_EQ(captioned.height, 2 * (64 + 22 + 8) + 8);
  EXPECT_EQ(Montage(images, {}, 10, 64).width, 5 * (64 + 8) + 8);  // no empty columns
}

TEST(PlotMontage, ScalesLetterboxesAndGreysImages) {
  Image red(3, 20, 40, 0.0f);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 40; ++x) red.at(0, y, x) = 1.0f;
  const Image grey(1, 40, 20, 0.5f);
  const Image im = Montage({red, grey}, {}, 2, 64);
  // Cell 0 at (8, 8): the 40 x 20 image becomes 64 x 32, centred vertically.
  EXPECT_TRUE(Near(im, 8 + 32, 8 + 32, {1, 0, 0}, 0.01f));
  EXPECT_TRUE(Near(im, 8 + 32, 8 + 20, {1, 0, 0}, 0.01f));
  EXPECT_TRUE(Near(im, 8 + 32, 8 + 10, {1, 1, 1}, 0.01f));  // letterbox above it
  // Cell 1 at (80, 8): the 20 x 40 image becomes 32 x 64, centred horizontally.
  EXPECT_TRUE(Near(im, 80 + 32, 8 + 32, {0.5f, 0.5f, 0.5f}, 0.01f));
  EXPECT_TRUE(Near(im, 80 + 10, 8 + 32, {1, 1, 1}, 0.01f));
}

TEST(PlotMontage, DrawsCaptionsUnderTheCells) {
  const std::vector<Image> images(2, Image(3, 64, 64, 1.0f));
  const Image im = Montage(images, {"scan 0", ""}, 2, 64);
  const auto dark_in_strip = [&](int x0) {
    int n = 0;
    for (int y = 8 + 64; y < 8 + 64 + 22; ++y)
      for (int x = x0; x < x0 + 64; ++x) n += im.at(0, y, x) < 0.5f;
    return n;
  };
  EXPECT_GT(dark_in_strip(8), 10);
  EXPECT_EQ(dark_in_strip(80), 0);
}

TEST(PlotMontage, RejectsBadInput) {
  const Image ok(3, 8, 8, 0.0f);
  EXPECT_THROW(Montage({}, {}, 3), Error);
  EXPECT_THROW(Montage({Image(2, 8, 8)}, {}, 3), Error);
  EXPECT_THROW(Montage({Image(3, 0, 8)}, {}, 3), Error);
  EXPECT_THROW(Montage({ok}, {}, 0), Error);
  EXPECT_THROW(Montage({ok}, {"a", "b"}, 3), Error);
  EXPECT_THROW(Montage({ok}, {}, 3, 8), Error);
}

// A 48-px map figure is scaled up 11 times (to 528 px, at least 512) by whole pixels, and the key
// strip beneath holds the scale bar (ink), the swatches (their colour) and the colour bar.
TEST(MapFigure, IsScaledUpByWholePixelsWithItsKeyBeneath) {
  Image map(3, 40, 48, 0.5f);
  map.at(0, 0, 0) = 1.0f;  // a red-ish corner pixel
  MapFigureKey key;
  key.mpp = 1.83;
  key.entries = {{{0.0f, 0.0f, 1.0f}, "blue"}};
  key.colour_bar = {{0.0f, 0.0f, 0.0f}, {1.0f, 1.0f, 1.0f}};
  key.colour_bar_left = "dark";
  key.colour_bar_right = "bright";
  const Image out = MapFigureWithKey(map, key);
  ASSERT_EQ(out.width, 48 * 11);
  ASSERT_GT(out.height, 40 * 11 + 60);
  // The corner pixel became an 11 x 11 block, its neighbour stayed grey.
  EXPECT_NEAR(out.at(0, 10, 10), 1.0f, 1.0f / 255);
  EXPECT_NEAR(out.at(1, 10, 10), 0.5f, 1.0f / 255);
  EXPECT_NEAR(out.at(0, 11, 11), 0.5f, 1.0f / 255);
  // The strip: white but for the key's marks; a blue swatch and black ink somewhere in it.
  bool blue = false, ink = false;
  for (int y = 40 * 11; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      blue |= out.at(2, y, x) > 0.9f && out.at(0, y, x) < 0.1f && out.at(1, y, x) < 0.1f;
      ink |= out.at(0, y, x) < 0.15f && out.at(1, y, x) < 0.15f && out.at(2, y, x) < 0.15f;
    }
  EXPECT_TRUE(blue);
  EXPECT_TRUE(ink);
  // A large figure keeps its pixels; a figure that is not RGB is an error.
  EXPECT_EQ(MapFigureWithKey(Image(3, 600, 700, 0.2f), MapFigureKey{}).width, 700);
  EXPECT_THROW(MapFigureWithKey(Image(1, 10, 10), key), Error);
}

}  // namespace
}  // namespace ecml::report
