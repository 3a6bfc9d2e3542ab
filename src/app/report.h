#pragma once
// report.html: one self-contained page (opens offline from disk) with an interactive 3D view of
// scan, plate and landmarks (three.js inlined), fit and thickness maps with colour scales in mm,
// the diagnosis, parameters, checks and timings, and still pictures for print.
#include "anatomy/cleft.h"
#include "app/render.h"
#include "mesh/mesh.h"

#include <nlohmann/json.hpp>

#include <functional>
#include <string>

namespace cleftplate::app {

struct ReportMeshes {
  const Mesh* scan = nullptr;      // output units
  const Mesh* plate = nullptr;     // the closed solid, output units
  const Mesh* intaglio = nullptr;  // the tissue side, output units
  Landmarks landmarks;             // output units
  Eigen::Matrix3d scan_to_canonical = Eigen::Matrix3d::Identity();  // orients the views (DESIGN §2 frame)
  const Mesh* scan_display = nullptr;  // display_copy(*scan), when made already
  const std::string* scan_view = nullptr;  // display_view_json(*scan_display), when made already
  double picture_margin = 0;  // output units: the still pictures frame the scan and this much around it
  std::function<double(const Eigen::Vector3d&)> distance_to_scan;  // output units; empty: searched here
};

/// The scan as the views draw it: itself up to 80k triangles, else an evenly resampled copy of
/// about 40k vertices (pages stay a few MB, the view the same).
Mesh display_copy(const Mesh& scan);

/// What the 3D views draw, as JSON: {scan, plate (with per-vertex thickness), intaglio (with
/// per-vertex distance to the scan), landmarks, view (the rotation that shows the palate from
/// below), scales (the colour scales' ends, mm)}. Meshes are {"v": [x, y, z, …], "f": [a, b, c, …],
/// "value": […]}; scans over 80k triangles are resampled to about 40k vertices.
std::string view_json(const nlohmann::json& report, const ReportMeshes& meshes);

/// The scan's part of view_json, from its display copy: made ahead of the design's end.
std::string display_view_json(const Mesh& scan_display);

/// The rotation (row-major 3×3) that turns the scan into the oral view: the palate from below,
/// anterior up, the patient's left on the right.
nlohmann::json oral_view(const Eigen::Matrix3d& scan_to_canonical);

/// {scan} alone, as view_json's: the view of a scan before any design.
std::string scan_view_json(const Mesh& scan);

/// The page for a design's report.json with the view data of `view_json` and the still pictures
/// of `report_pictures` (two calls apart, so that both can be made at once). The interactive view
/// needs three.js from the web front end's packages (web/node_modules, installed by
/// scripts/install-deps.sh); without it the page says so and keeps everything else.
std::string report_html(const nlohmann::json& report, const std::string& view, const std::string& pictures);
/// The scan drawn alone in the page's still pictures, from its display copy (output units), the
/// views' frame and ReportMeshes::picture_margin: a design draws them while it registers, and
/// report_pictures draws the plate over them.
struct ScanPictures {
  std::vector<Picture> views;  // below, side
};
ScanPictures scan_pictures(const Mesh& scan_display, const Eigen::Matrix3d& scan_to_canonical, double margin);
/// The page's still pictures of the plate on the scan, from below and from the side (both at once).
/// Each frames the scan and the margin around it, or, where the plate reaches beyond that (a nasal
/// stent may), the scan and the plate and the margin. With `drawn` (of the same scan, frame and
/// margin), the plate is drawn over those pictures of the scan where it lies within their frame.
std::string report_pictures(const ReportMeshes& meshes, const ScanPictures* drawn = nullptr);

/// Per-vertex wall thickness of a closed, outward-oriented mesh: the distance along the inward
/// normal to the opposite side (0 where the ray finds nothing).
std::vector<double> vertex_thickness(const Mesh& solid);

/// Per-vertex distance (mm) to the closest point of `surface`.
std::vector<double> distance_to(const Mesh& mesh, const Mesh& surface);

}  // namespace cleftplate::app
