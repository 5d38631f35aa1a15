/// BEVs for a sensor at any mount (ModelSpec::mount_height_m): the points higher than the training
/// sensor's height above the scan's fitted ground plane, which for the training sensor on flat
/// ground is the paper's z > 0, and from a higher or lower sensor is what the training sensor saw.
#include <gtest/gtest.h>

#include "ecml/bev/bev_renderer.h"
#include "ecml/model/model_spec.h"
#include "ecml/core/pose.h"
#include "testing.h"

namespace ecml::model {
namespace {

int Occupied(const Image& bev) {
  int n = 0;
  for (int i = 0; i < bev.width * bev.height; ++i) n += bev.plane(0)[i] > 0;
  return n;
}

/// Flat ground `mount_m` below the sensor (a ring of returns out to 25 m) and posts 10-30 m away
/// whose tops stand `top_m` above the ground.
PointCloud Scene(double mount_m, double top_m) {
  PointCloud c;
  for (int r = 3; r <= 25; ++r)
    for (int a = 0; a < 360; a += 2) {
      const double t = a * kPi / 180.0;
      c.points.push_back({static_cast<float>(r * std::cos(t)), static_cast<float>(r * std::sin(t)),
                          static_cast<float>(-mount_m), 0.2f});
    }
  for (int k = 0; k < 12; ++k)
    for (double z = 0.1; z <= top_m; z += 0.1)
      c.points.push_back({static_cast<float>(10 + 2 * k), static_cast<float>(3 * k - 15), static_cast<float>(z - mount_m), 0.5f});
  return c;
}

TEST(MountHeight, OlderModelFilesMeanTheDefaultMountAndZeroMeansTheSensorFrame) {
  ModelSpec s;
  s.arch = "siamese";
  nlohmann::json j = ToJson(s);
  EXPECT_DOUBLE_EQ(j.at("mount_height_m").get<double>(), kDefaultMountHeightM);
  j.erase("mount_height_m");  // a file written before the field
  EXPECT_DOUBLE_EQ(ModelSpecFromJson(j).mount_height_m, kDefaultMountHeightM);
  j["mount_height_m"] = 0.0;
  const ModelSpec sensor = ModelSpecFromJson(j);
  EXPECT_EQ(BevOptionsFor(sensor).height_reference, bev::HeightReference::kSensor);
  EXPECT_DOUBLE_EQ(BevOptionsFor(sensor).min_height_m, 0.0);
  const bev::BevOptions mounted = BevOptionsFor(s);
  EXPECT_EQ(mounted.height_reference, bev::HeightReference::kGroundPlane);
  EXPECT_DOUBLE_EQ(mounted.min_height_m, kDefaultMountHeightM);
  j["mount_height_m"] = 11.0;
  EXPECT_NE(testing::ErrorOf([&] { ModelSpecFromJson(j, "m.ecml"); }).find("m.ecml: mount_height_m must be within 0..10 m"),
            std::string::npos);
  // A spec asking for the ground reference itself keeps its own threshold.
  s.height_reference = "ground";
  s.min_height_m = 0.3;
  EXPECT_DOUBLE_EQ(BevOptionsFor(s).min_height_m, 0.3);
}

TEST(MountHeight, ASensorAtAnyHeightSeesWhatTheTrainingSensorSaw) {
  ModelSpec s;
  s.arch = "siamese";
  const bev::BevRenderer mounted(BevOptionsFor(s));
  s.mount_height_m = 0;
  const bev::BevRenderer sensor_frame(BevOptionsFor(s));
  // The training sensor (1.73 m): the same BEV either way.
  const PointCloud train = Scene(1.73, 1.9);
  EXPECT_EQ(Occupied(mounted.Render(train, 0.4)), Occupied(sensor_frame.Render(train, 0.4)));
  // Posts 1.9 m tall: above the training sensor, below a 2.03 m roof mount and above a 0.95 m one.
  const int seen = Occupied(mounted.Render(train, 0.4));
  EXPECT_EQ(seen, 12);
  EXPECT_EQ(Occupied(mounted.Render(Scene(2.03, 1.9), 0.4)), seen);
  EXPECT_EQ(Occupied(mounted.Render(Scene(0.95, 1.9), 0.4)), seen);
  EXPECT_THROW(sensor_frame.Render(Scene(2.03, 1.9), 0.4), Error);  // z > 0 sees nothing from the roof
  // Posts 1.5 m tall (a car): the training sensor never saw them; the bumper mount's z > 0 would.
  EXPECT_GT(Occupied(sensor_frame.Render(Scene(0.95, 1.5), 0.4)), 0);
  EXPECT_THROW(mounted.Render(Scene(0.95, 1.5), 0.4), Error);
}

}  // namespace
}  // namespace ecml::model
