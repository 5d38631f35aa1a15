#pragma once
/// CLI flags shared by the commands that render BEVs (bev; localize and train take theirs from
/// the model file).
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/defaults.h"

namespace ecml::app {

struct BevFlags {
  int size_px = kDefaultTilePx;
  double mpp = kDefaultMpp;
  std::vector<std::string> channels{"occupancy"};
  std::string height_reference = "sensor";
  double min_height_m = 0.0;
  double max_height_m = 1e9;
  double intensity_scale = 1.0;

  void Add(CLI::App& cmd) {
    cmd.add_option("--size-px", size_px, "BEV width and height in pixels")->capture_default_str();
    cmd.add_option("--mpp", mpp, "BEV resolution in metres per pixel")->capture_default_str();
    cmd.add_option("--channels", channels,
                   "BEV channels: occupancy, max_height, intensity, density (several allowed)")
        ->capture_default_str();
    cmd.add_option("--height-ref", height_reference,
                   "height reference: sensor (paper: keep z > min) or ground (fitted plane)")
        ->capture_default_str();
    cmd.add_option("--min-height-m", min_height_m, "keep points strictly above this height, metres")
        ->capture_default_str();
    cmd.add_option("--max-height-m", max_height_m, "and at or below this height, metres");
    cmd.add_option("--intensity-scale", intensity_scale,
                   "divide intensity by this (1 for KITTI reflectance, 255 for 8-bit)")
        ->capture_default_str();
  }

  bev::BevOptions ToOptions() const {
    bev::BevOptions o;
    o.size_px = size_px;
    o.mpp = mpp;
    o.channels.clear();
    for (const auto& name : channels) o.channels.push_back(bev::ParseBevChannel(name));
    o.height_reference = bev::ParseHeightReference(height_reference);
    o.min_height_m = min_height_m;
    o.max_height_m = max_height_m;
    o.intensity_scale = intensity_scale;
    return o;
  }
};

}  // namespace ecml::app
