/// Our BEV against the ECML authors' own renderings of their real scans
/// (../shared/fixtures/ecml-sample: 256 px scatter images, white points on black). Their images
/// carry no scale, so the test searches the scale and the orientation that match best, then
/// asserts that the match is good and that one scale and orientation explain all five scans.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/pose.h"
#include "ecml/io/image_io.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::bev {
namespace {

namespace fs = std::filesystem;

/// Binary mask (row-major), dilated by one pixel so that a scatter marker and a cell meet.
std::vector<char> Mask(const Image& im, float threshold) {
  std::vector<char> m(static_cast<std::size_t>(im.width * im.height), 0);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      bool on = false;
      for (int c = 0; c < im.channels && !on; ++c) on = im.at(c, y, x) > threshold;
      if (!on) continue;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int yy = y + dy, xx = x + dx;
          if (yy >= 0 && xx >= 0 && yy < im.height && xx < im.width) m[static_cast<std::size_t>(yy * im.width + xx)] = 1;
        }
    }
  return m;
}

double Iou(const std::vector<char>& a, const std::vector<char>& b) {
  std::size_t inter = 0, uni = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    inter += a[i] && b[i];
    uni += a[i] || b[i];
  }
  return uni ? static_cast<double>(inter) / static_cast<double>(uni) : 0.0;
}

struct Match {
  double iou = 0, mpp = 0;
  int quarter_turns = 0;
  bool mirrored = false;
};

TEST(AuthorsBev, OursMatchesTheirRenderingsAtOneScaleAndOrientation) {
  ECML_REQUIRE_SHARED(shared);
  const fs::path route = fs::path(shared) / "fixtures/ecml-sample/2_2024-02-15-14-03-43_0";
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(route / "lidar_data")) scans.push_back(e.path());
  std::sort(scans.begin(), scans.end());
  ASSERT_EQ(scans.size(), 5u);

  std::vector<Match> best(scans.size());
  for (std::size_t i = 0; i < scans.size(); ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "img_%010zu.png", i);
    const Image theirs = io::ReadImage((route / "lidar_imgs" / name).string());
    ASSERT_EQ(theirs.width, 256);
    const auto their_mask = Mask(theirs, 0.5f);
    PointCloud cloud = io::ReadPointCloud(scans[i].string());
    auto score = [&](double mpp, int q, bool mirror) {
      PointCloud c = cloud;
      if (mirror) for (auto& p : c.points) p.y = -p.y;
      BevOptions o;
      o.size_px = 256;
      o.mpp = mpp;
      const double iou = Iou(Mask(BevRenderer(o).Render(c, DegToRad(90.0 * q)), 0.5f), their_mask);
      if (iou > best[i].iou) best[i] = {iou, mpp, q, mirror};
    };
    // Coarse: every orientation and mirror image, 0.20 .. 1.00 m/px; fine: +-0.02 at 0.002.
    for (int mirror = 0; mirror < 2; ++mirror)
      for (int q = 0; q < 4; ++q)
        for (double mpp = 0.20; mpp <= 1.0001; mpp += 0.02) score(mpp, q, mirror == 1);
    const Match coarse = best[i];
    for (double mpp = coarse.mpp - 0.02; mpp <= coarse.mpp + 0.02; mpp += 0.002)
      score(mpp, coarse.quarter_turns, coarse.mirrored);
    std::printf("scan %zu: best IoU %.3f at %.3f m/px, %d quarter turns, %s\n", i, best[i].iou,
                best[i].mpp, best[i].quarter_turns, best[i].mirrored ? "mirrored" : "not mirrored");
  }
  for (const Match& m : best) {
    EXPECT_GT(m.iou, 0.55);  // measured 0.64-0.65 (scatter markers vs cells)
    EXPECT_NEAR(m.mpp, best[0].mpp, 0.011);
    EXPECT_EQ(m.quarter_turns, best[0].quarter_turns);
    EXPECT_EQ(m.mirrored, best[0].mirrored);
  }
}

}  // namespace
}  // namespace ecml::bev
