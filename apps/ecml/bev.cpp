/// `ecml bev`: render a scan's birds-eye view to an image (how users eyeball their data).
#include <cmath>
#include <cstdio>
#include <memory>

#include "bev_options.h"
#include "command.h"
#include "ecml/bev/bev_renderer.h"
#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/io/image_io.h"
#include "ecml/io/point_cloud_reader.h"

namespace ecml::app {
namespace {

struct BevArgs {
  std::string scan, out;
  double heading_deg = 0.0;
  int scale = 1;
  BevFlags bev;
};

/// Channels side by side (one grey image), each upscaled by `scale` (nearest neighbour).
Image Montage(const Image& bev, int scale) {
  Image out(1, bev.height * scale, bev.width * bev.channels * scale);
  for (int c = 0; c < bev.channels; ++c)
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < bev.width * scale; ++x)
        out.at(0, y, c * bev.width * scale + x) = bev.at(c, y / scale, x / scale);
  return out;
}

void Run(const BevArgs& args) {
  if (std::abs(args.heading_deg) > 360.0) Fail("--heading must be within ±360 degrees, got ", args.heading_deg);
  const PointCloud cloud = io::ReadPointCloud(args.scan);
  const bev::BevRenderer renderer(args.bev.ToOptions());
  const Image image = renderer.Render(cloud, DegToRad(args.heading_deg));
  io::WriteImage(args.out, Montage(image, args.scale));
  std::size_t on = 0;
  for (float v : image.data) on += v > 0;
  std::printf("%s: %zu points (%zu non-finite dropped) -> %dx%d BEV at %.2f m/px, %zu occupied cells -> %s\n",
              args.scan.c_str(), cloud.size(), cloud.dropped_nonfinite, image.width, image.height,
              renderer.options().mpp, on, args.out.c_str());
}

void Setup(CLI::App& root) {
  auto args = std::make_shared<BevArgs>();
  CLI::App* cmd = root.add_subcommand(
      "bev", "Render a lidar scan to a birds-eye-view image (+x east, +y south, vehicle at the centre)");
  cmd->add_option("--scan", args->scan, "point cloud: KITTI .bin, .pcd, .npy or .las")->required()->check(CLI::ExistingFile);
  cmd->add_option("--heading", args->heading_deg,
                  "vehicle heading in degrees, counter-clockwise from east (KITTI OXTS yaw); "
                  "0 draws the vehicle's forward axis pointing east (right)")
      ->capture_default_str();
  cmd->add_option("--out", args->out, "output image (PNG); channels are placed side by side")->required();
  cmd->add_option("--scale", args->scale, "upscale factor for viewing (nearest neighbour)")
      ->capture_default_str()->check(CLI::Range(1, 64));
  args->bev.Add(*cmd);
  cmd->callback([args] { Run(*args); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
