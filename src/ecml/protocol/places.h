#pragma once
/// Preparing a protocol's places: a raster crop is cut from its raster (every GeoTIFF of the
/// folder, physically, geo::CropRaster) into DATA/NAME-world and scanned by the place's sensor
/// along planned routes into DATA/NAME (an `ecml simulate` folder: map.tif, drive_*); a
/// procedural place is generated and scanned the same way; a route is used where it lies.
/// A prepared place carries DATA/NAME/place.json, written last: a folder whose place.json
/// matches the place's settings is reused, any other is prepared again.
#include <string>
#include <vector>

#include "ecml/protocol/protocol_spec.h"
#include "ecml/train/train_config.h"

namespace ecml::protocol {

/// Prepares `name` (when not already prepared) and returns its frames' sources.
std::vector<train::DriveSource> PreparePlace(const ProtocolSpec& spec, const std::string& name, bool progress);

/// The distance between the written crops of the fold's test place and each of its training
/// places on the same raster (read back from the files; a training place not prepared yet by its
/// box): throws ecml::Error when one is nearer
/// than spec.min_gap_m. Returns the smallest gap, or -1 when no training place shares the raster.
double CheckWrittenGap(const ProtocolSpec& spec, const Fold& fold);

/// The folder a place is prepared into.
std::string PlaceDir(const ProtocolSpec& spec, const std::string& name);

}  // namespace ecml::protocol
