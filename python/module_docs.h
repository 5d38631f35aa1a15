#pragma once
/// The documentation help(ecml) shows (the stub, ecml.pyi, gives the types).

namespace ecml_python {
constexpr const char* kModuleDoc = R"(Localize a lidar scan on a georeferenced aerial image, on a CPU.

    import ecml
    localizer = ecml.Localizer()                    # the shipped models
    map = ecml.Map.open("map.tif")                   # any GDAL raster, onto the 1.83 m/px grid
    points = ecml.read_scan("scan.bin")              # float32 [N, 4]: x, y, z, intensity
    fix = localizer.localize(points, map, heading_deg=90.0)
    print(fix.easting, fix.northing, fix.heading_deg, fix.reliable)

Headings are degrees counter-clockwise from east (a KITTI OXTS yaw in degrees), the direction of
the vehicle's +x axis. Map pixels are the working grid's (north up, Map.mpp metres); the x_px,
y_px of a result are the source raster's, as `ecml localize --json` gives them. Errors raise
ValueError (bad input) or OSError (a file that cannot be read) with the library's message.
Importing the module makes glibc's malloc keep large freed blocks for reuse, as the CLI does
(ECML_MALLOC_DEFAULT=1 before the import keeps glibc's defaults).)";

constexpr const char* kLocalizationDoc = R"(One fix: the fields of `ecml localize --json` as attributes
(x_px, y_px, easting, northing, lat, lon, heading_deg, crs, energy, confidence, reliable, reasons,
posterior, hypotheses, search, precision, seconds, ...; docs/output-json.md). A tracked frame
(Tracker.step) has the fields of `ecml track`'s JSON lines, its `belief` included.)";

constexpr const char* kMapDoc = R"(An aerial image on the models' north-up working grid.

Map.open(path, mpp=1.83, source_mpp=None): any raster GDAL opens, warped onto a grid of `mpp`
metres per pixel in a metric CRS (its own, or the UTM zone of its centre); a plain image needs
its resolution, `source_mpp`. Map.from_array(rgb, mpp=None, geotransform=None, crs="",
working_mpp=1.83): an array [H, W, 3] (uint8, or floats within [0, 1]) placed as a file would be:
by GDAL's six-number `geotransform` and `crs` (WKT or "EPSG:NNNN"), or as a plain image of `mpp`
metres per pixel. Helpers convert working-grid pixels to the CRS, to WGS84 lat/lon and to the
source raster's pixels, and back.)";

constexpr const char* kLocalizerDoc = R"(The models of `ecml localize`, loaded once, for many scans and maps.

Localizer(models=None, search="default", precision="auto", threads=0): models None is the
shipped default (two dense models pooled), else a model file or a list of them (the first
scores, the others are pooled with it); search "default", "cascade", "two-stage" or
"exhaustive"; precision "auto" (bf16 where the CPU has native bf16), "fp32" or "bf16"; threads
of the models (0: LibTorch's default).

localize() releases the GIL while it searches. Calls on one Localizer from several threads are
safe and run one at a time; one Localizer per thread runs them side by side.)";

constexpr const char* kLocalizeDoc = R"(localize(points, map, heading_deg=None, heading_tolerance_deg=10, heatmap=True) -> Localization

`points` [N, 3] or [N, 4] (x forward, y left, z up in metres, and intensity) in the sensor
frame: a C-contiguous, finite float32 [N, 4] array is read in place, without a copy; any other is
copied (non-finite points dropped). The compass prior heading_deg +- heading_tolerance_deg is
searched at 1-degree steps; None: the full circle. ValueError for bad points, a map at another
resolution, or a scan with no point the models can use. heatmap=False leaves the result's
heatmap None (and its drawing undone).)";

constexpr const char* kTrackerDoc = R"(The particle filter of `ecml track` over (x, y, heading), one scan at a time.

Tracker(localizer, map, heading_deg=None, heading_tolerance_deg=10, particles=2000, seed=1): it
starts from the first scan's one-shot posterior (the compass prior, or None: the full circle),
relocalises when the scans stop agreeing with the belief, and once converged scores only the
belief's support. Needs dense models (the shipped default is).)";

constexpr const char* kStepDoc = R"(step(points, odometry=None) -> Localization

Predicts by `odometry` since the previous frame, (forward_m, left_m, turn_deg counter-clockwise;
None at the first frame), then weighs by the scan (None: no scan this frame, dead-reckoned).
Gives the frame as `ecml track` writes it: the estimate, reliable, reasons and the belief (mean,
covariance, modes, converged, lost).)";

constexpr const char* kReadScanDoc = R"(read_scan(path) -> float32 array [N, 4] (x, y, z, intensity)

A KITTI .bin, PCD, NPY or LAS file, in the reader's own memory (no copy). OSError names the file
and the problem.)";

constexpr const char* kRenderBevDoc = R"(render_bev(points, heading_deg, size_px=64, mpp=1.83) -> float32 array [size_px, size_px]

The scan's bird's-eye view, north up, the vehicle at `heading_deg`: the occupancy of the points
above the sensor (the paper's z > 0 BEV). ValueError when no point is.)";


}  // namespace ecml_python
