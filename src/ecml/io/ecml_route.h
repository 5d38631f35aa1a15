#pragma once
/// A route in the layout the ECML authors publish with their code (real lidar of their vehicle):
///   lidar_data/STAMP.npy            one scan per file (NumPy structured x, y, z, intensity, ring)
///   NAME_gps_synced.txt             per scan [stamp_ns, lat, lon]
///   NAME_odom_synced.txt            per scan [stamp_ns, utm_e, utm_n, qz, qw]: heading = 2 atan2(qz, qw)
///   sat_images/pixel_gps.txt        per scan [x, y]: the vehicle's pixel on the zoom-18 grid
///   sat_images/processed_maps64/map_TX_TY.png   the satellite map, that grid shrunk 4 times
/// Scans pair with the text files' lines by index (the files are "synced").
#include <string>
#include <vector>

namespace ecml::io {

struct EcmlRouteFrame {
  std::string scan_path;     ///< lidar_data/STAMP.npy
  double lat = 0, lon = 0;   ///< GPS, degrees
  double utm_e = 0, utm_n = 0;
  double heading_grid_rad = 0;    ///< 2 atan2(qz, qw): counter-clockwise from the UTM grid's east
  double label_x = 0, label_y = 0;  ///< the authors' vehicle pixel on the zoom-18 grid
};

struct EcmlRoute {
  std::string root;
  std::string map_path;    ///< the map image
  int map_zoom = 18;       ///< zoom of the tile grid the labels are on
  int map_shrink = 4;      ///< the map image is that grid shrunk this many times
  std::vector<EcmlRouteFrame> frames;
};

/// True when `dir` looks like such a route (lidar_data/ and sat_images/pixel_gps.txt).
bool IsEcmlRoute(const std::string& dir);

/// Reads the route at `dir`; throws ecml::Error naming the missing or malformed file.
EcmlRoute ReadEcmlRoute(const std::string& dir);

}  // namespace ecml::io
