#include "app/report.h"

#include "app/render.h"
#include "landmarks/operators.h"
#include "mesh/geometry.h"
#include "mesh/spatial.h"

#include <tbb/parallel_for.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <system_error>

#ifndef CLEFTPLATE_WEB_DIR
#define CLEFTPLATE_WEB_DIR "web"
#endif

namespace cleftplate::app {

Mesh display_copy(const Mesh& scan) {
  if (scan.num_triangles() <= 80000) return scan;
  return resample_for_network(scan, ResampleOptions{40000, 60, false});
}

namespace {

std::string base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned char)bytes[i] << 16 | (unsigned char)bytes[i + 1] << 8 | (unsigned char)bytes[i + 2];
    for (int s = 18; s >= 0; s -= 6) out += table[(v >> s) & 63];
  }
  if (i < bytes.size()) {
    unsigned v = (unsigned char)bytes[i] << 16;
    if (i + 1 < bytes.size()) v |= (unsigned char)bytes[i + 1] << 8;
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

/// Appends `value` as printf's "%.<precision>f" would write it (std::to_chars rounds the same way, from
/// the exact binary value, several times faster).
void append_fixed(std::string& out, double value, int precision) {
  char text[64];
  const auto [end, error] = std::to_chars(text, text + sizeof text, value, std::chars_format::fixed, precision);
  if (error != std::errc()) throw std::runtime_error("a number too long for the report");
  out.append(text, end);
}

void append_integer(std::string& out, int value) {
  char text[16];
  const auto [end, error] = std::to_chars(text, text + sizeof text, value);
  out.append(text, end);
}

/// {"v": [x, y, z, …], "f": [a, b, c, …]} with 0.01 mm precision (small pages, exact enough to view).
void append_mesh(std::string& out, const Mesh& mesh, const std::vector<double>* values = nullptr) {
  out += "{\"v\":[";
  for (int v = 0; v < mesh.num_vertices(); ++v)
    for (int k = 0; k < 3; ++k) {
      if (v || k) out += ',';
      append_fixed(out, mesh.vertices(v, k), 2);
    }
  out += "],\"f\":[";
  for (int t = 0; t < mesh.num_triangles(); ++t)
    for (int k = 0; k < 3; ++k) {
      if (t || k) out += ',';
      append_integer(out, mesh.triangles(t, k));
    }
  out += "]";
  if (values) {
    out += ",\"value\":[";
    for (size_t i = 0; i < values->size(); ++i) {
      if (i) out += ',';
      append_fixed(out, (*values)[i], 3);
    }
    out += "]";
  }
  out += "}";
}

/// The scan as the 3D views draw it. Large scans are shown as an evenly resampled copy: pages stay
/// a few MB, the view the same.
void append_scan(std::string& out, const Mesh& scan) { append_mesh(out, display_copy(scan)); }

std::string three_js() {
  const char* dir = std::getenv("CLEFTPLATE_WEB");
  const std::string path = std::string(dir && *dir ? dir : CLEFTPLATE_WEB_DIR) + "/node_modules/three/build/three.min.js";
  std::ifstream in(path, std::ios::binary);
  if (!in) return "";
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string row(const std::string& name, const std::string& value, int ok = -1) {
  const char* cls = ok < 0 ? "" : ok ? " class=\"ok\"" : " class=\"bad\"";
  return "<tr><th>" + escape(name) + "</th><td" + cls + ">" + escape(value) + "</td></tr>";
}

std::string number(double v, const char* format = "%.2f") {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

const char* kViewer = R"JS(
(function () {
  const data = JSON.parse(document.getElementById('report-data').textContent);
  const box = document.getElementById('view');
  if (typeof THREE === 'undefined') { box.textContent = 'The 3D view needs three.js, which was not installed with cleftplate.'; return; }
  let renderer;
  try { renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true}); }
  catch (e) { box.textContent = 'This browser cannot show WebGL: see the pictures below.'; return; }
  const width = box.clientWidth, height = 560;
  renderer.setSize(width, height);
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  box.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf7f7f7);
  const camera = new THREE.PerspectiveCamera(35, width / height, 0.1, 5000);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 0.7));
  const sun = new THREE.DirectionalLight(0xffffff, 0.6);
  camera.add(sun);
  scene.add(camera);
  const ramp = [[0.19, 0.25, 0.65], [0.10, 0.60, 0.80], [0.30, 0.78, 0.35], [0.96, 0.84, 0.20], [0.84, 0.18, 0.15]];
  function colour(t) {
    t = Math.min(1, Math.max(0, t)) * (ramp.length - 1);
    const i = Math.min(ramp.length - 2, Math.floor(t)), f = t - i;
    return ramp[i].map((c, k) => c + f * (ramp[i + 1][k] - c));
  }
  function geometry(m, lo, hi) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(m.v, 3));
    g.setIndex(m.f);
    if (m.value && lo !== undefined) {
      const c = [];
      for (const v of m.value) c.push(...colour((v - lo) / (hi - lo)));
      g.setAttribute('color', new THREE.Float32BufferAttribute(c, 3));
    }
    g.computeVertexNormals();
    return g;
  }
  const group = new THREE.Group();
  scene.add(group);
  const scan = new THREE.Mesh(geometry(data.scan), new THREE.MeshLambertMaterial({color: 0xd8c2b2, side: THREE.DoubleSide, transparent: true, opacity: 0.55}));
  const plate = new THREE.Mesh(geometry(data.plate), new THREE.MeshLambertMaterial({color: 0x5a8cdc}));
  const thickness = new THREE.Mesh(geometry(data.plate, data.scales.thickness[0], data.scales.thickness[1]), new THREE.MeshLambertMaterial({vertexColors: true}));
  const fit = new THREE.Mesh(geometry(data.intaglio, data.scales.fit[0], data.scales.fit[1]), new THREE.MeshLambertMaterial({vertexColors: true, side: THREE.DoubleSide}));
  const marks = new THREE.Group();
  const bounds = new THREE.Box3().setFromBufferAttribute(scan.geometry.attributes.position);
  const radius = bounds.getSize(new THREE.Vector3()).length() / 2;
  for (const [name, p] of Object.entries(data.landmarks)) {
    const s = new THREE.Mesh(new THREE.SphereGeometry(radius / 60, 12, 8), new THREE.MeshLambertMaterial({color: 0xd01010}));
    s.position.set(p[0], p[1], p[2]);
    s.name = name;
    marks.add(s);
  }
  group.add(scan, plate, thickness, fit, marks);
  const centre = bounds.getCenter(new THREE.Vector3());
  group.position.copy(centre).multiplyScalar(-1);
  const pivot = new THREE.Group();
  scene.remove(group); pivot.add(group); scene.add(pivot);
  let distance = 3 * radius;
  function place() { camera.position.set(0, 0, distance); camera.lookAt(0, 0, 0); }
  place();
  let dragging = null;
  renderer.domElement.addEventListener('pointerdown', e => { dragging = [e.clientX, e.clientY]; });
  window.addEventListener('pointerup', () => { dragging = null; });
  window.addEventListener('pointermove', e => {
    if (!dragging) return;
    const dx = e.clientX - dragging[0], dy = e.clientY - dragging[1];
    dragging = [e.clientX, e.clientY];
    const q = new THREE.Quaternion().setFromEuler(new THREE.Euler(dy * 0.01, dx * 0.01, 0));
    pivot.quaternion.premultiply(q);
    draw();
  });
  renderer.domElement.addEventListener('wheel', e => { e.preventDefault(); distance *= Math.exp(e.deltaY * 0.001); place(); draw(); }, {passive: false});
  const legend = document.getElementById('legend');
  function show() {
    const mode = document.querySelector('input[name=mode]:checked').value;
    plate.visible = mode === 'plate';
    thickness.visible = mode === 'thickness';
    fit.visible = mode === 'fit';
    scan.visible = document.getElementById('show-scan').checked;
    marks.visible = document.getElementById('show-landmarks').checked;
    const scale = mode === 'plate' ? null : data.scales[mode];
    legend.style.display = scale ? 'block' : 'none';
    if (scale) {
      const canvas = legend.querySelector('canvas'), ctx = canvas.getContext('2d');
      for (let x = 0; x < canvas.width; ++x) {
        const c = colour(x / (canvas.width - 1)).map(v => Math.round(255 * v));
        ctx.fillStyle = 'rgb(' + c.join(',') + ')';
        ctx.fillRect(x, 0, 1, canvas.height);
      }
      legend.querySelector('.lo').textContent = scale[0].toFixed(2) + ' mm';
      legend.querySelector('.hi').textContent = scale[1].toFixed(2) + ' mm';
      legend.querySelector('.what').textContent = mode === 'fit' ? 'intaglio to scan' : 'wall thickness';
    }
    draw();
  }
  function draw() { renderer.render(scene, camera); }
  for (const input of document.querySelectorAll('#controls input')) input.addEventListener('change', show);
  const m = data.view;
  pivot.quaternion.setFromRotationMatrix(new THREE.Matrix4().set(m[0], m[1], m[2], 0, m[3], m[4], m[5], 0, m[6], m[7], m[8], 0, 0, 0, 0, 1));
  show();
})();
)JS";

}  // namespace

std::vector<double> vertex_thickness(const Mesh& solid) {
  const SurfaceLocator locator(solid);
  const Vertices normals = vertex_normals(solid, NormalWeighting::Area);
  std::vector<double> thickness(solid.num_vertices(), 0.0);
  tbb::parallel_for(0, solid.num_vertices(), [&](int v) {
    const Eigen::Vector3d n = normals.row(v).transpose();
    if (!(n.norm() > 0.5)) return;
    const auto hit = locator.first_hit(solid.vertex(v) - 1e-4 * n, -n.normalized(), -1, 1e-3);
    if (hit) thickness[v] = (hit->point - solid.vertex(v)).norm();
  });
  return thickness;
}

std::vector<double> distance_to(const Mesh& mesh, const ReportMeshes& meshes) {
  std::optional<SurfaceLocator> locator;
  if (!meshes.distance_to_scan) locator.emplace(*meshes.scan);
  std::vector<double> distance(mesh.num_vertices());
  tbb::parallel_for(0, mesh.num_vertices(), [&](int v) {
    distance[v] = locator ? locator->closest(mesh.vertex(v)).distance : meshes.distance_to_scan(mesh.vertex(v));
  });
  return distance;
}

nlohmann::json oral_view(const Eigen::Matrix3d& scan_to_canonical) {
  // The canonical frame, then a half turn about y so that −z (the tissue) faces the camera,
  // anterior up and the patient's left on the right (as the clinician facing the patient sees it).
  const Eigen::Matrix3d below = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix() * scan_to_canonical;
  nlohmann::json m = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.push_back(std::round(below(r, c) * 1e6) / 1e6);
  return m;
}

std::string display_view_json(const Mesh& scan_display) {
  std::string data;
  append_mesh(data, scan_display);
  return data;
}

std::string scan_view_json(const Mesh& scan) {
  std::string data = "{\"scan\":";
  append_scan(data, scan);
  return data + "}";
}

namespace {
/// The scan as the views draw it: `meshes.scan_display`, or its display copy made here once.
const Mesh& displayed_scan(const ReportMeshes& meshes, std::optional<Mesh>& made) {
  if (meshes.scan_display) return *meshes.scan_display;
  if (!made) made = display_copy(*meshes.scan);
  return *made;
}
}  // namespace

std::string view_json(const nlohmann::json& report, const ReportMeshes& meshes) {
  const double thickness_wanted = report["parameters"]["thickness_mm"].get<double>();
  const std::vector<double> thickness = vertex_thickness(*meshes.plate);
  const std::vector<double> distance = distance_to(*meshes.intaglio, meshes);
  std::string data = "{\"scan\":";
  std::optional<Mesh> made;
  if (meshes.scan_view) data += *meshes.scan_view;
  else append_mesh(data, displayed_scan(meshes, made));
  data += ",\"plate\":";
  append_mesh(data, *meshes.plate, &thickness);
  data += ",\"intaglio\":";
  append_mesh(data, *meshes.intaglio, &distance);
  nlohmann::json marks = nlohmann::json::object();
  for (const auto& [name, p] : meshes.landmarks) marks[name] = {p.x(), p.y(), p.z()};
  data += ",\"landmarks\":" + marks.dump();
  data += ",\"view\":" + oral_view(meshes.scan_to_canonical).dump();
  data += ",\"scales\":{\"fit\":[0,0.5],\"thickness\":[" + number(0.5 * thickness_wanted) + "," + number(1.5 * thickness_wanted) + "]}}";
  return data;
}

namespace {

constexpr std::array<View, 2> kPictureViews = {View::Below, View::Side};
constexpr std::array<unsigned char, 3> kScanColour = {215, 195, 180}, kPlateColour = {90, 140, 220};

RenderOptions picture_options(View view, double margin) {
  RenderOptions options;
  options.view = view;
  options.width = options.height = 700;
  options.margin = margin;
  return options;
}

/// The pictures assume the canonical frame: a mesh is turned into it first.
Mesh turned(const Mesh& mesh, const Eigen::Matrix3d& scan_to_canonical) {
  Mesh view = mesh;
  Eigen::Matrix4d turn = Eigen::Matrix4d::Identity();
  turn.topLeftCorner<3, 3>() = scan_to_canonical;
  transform(view, turn);
  return view;
}

}  // namespace

ScanPictures scan_pictures(const Mesh& scan_display, const Eigen::Matrix3d& scan_to_canonical, double margin) {
  const Mesh scan_view = turned(scan_display, scan_to_canonical);
  ScanPictures drawn;
  for (View view : kPictureViews) {
    drawn.views.emplace_back(std::vector<const Mesh*>{&scan_view}, picture_options(view, margin));
    drawn.views.back().draw(scan_view, kScanColour);
  }
  return drawn;
}

std::string report_pictures(const ReportMeshes& meshes, const ScanPictures* drawn) {
  const Mesh plate_view = turned(*meshes.plate, meshes.scan_to_canonical);
  std::optional<Mesh> made;
  std::optional<ScanPictures> own;  // the scan's pictures, drawn here when not given
  if (!drawn) {
    own = scan_pictures(displayed_scan(meshes, made), meshes.scan_to_canonical, meshes.picture_margin);
    drawn = &*own;
  }
  std::optional<Mesh> scan_view;  // turned here only where the plate reaches beyond the scan's frame
  std::array<bool, 2> framed{};
  for (size_t k = 0; k < kPictureViews.size(); ++k) {
    framed[k] = drawn->views[k].frames(plate_view);
    if (!framed[k] && !scan_view) scan_view = turned(displayed_scan(meshes, made), meshes.scan_to_canonical);
  }
  std::array<std::string, 2> pictures;
  tbb::parallel_for(0, 2, [&](int k) {
    const View view = kPictureViews[static_cast<size_t>(k)];
    std::optional<Picture> picture;
    if (framed[static_cast<size_t>(k)]) {
      picture.emplace(drawn->views[static_cast<size_t>(k)]);
    } else {
      picture.emplace(std::vector<const Mesh*>{&*scan_view, &plate_view}, picture_options(view, meshes.picture_margin));
      picture->draw(*scan_view, kScanColour);
    }
    picture->draw(plate_view, kPlateColour);
    pictures[static_cast<size_t>(k)] = std::string("<img alt=\"plate on scan, ") + (view == View::Below ? "from below" : "from the side") +
                                       "\" src=\"data:image/png;base64," + base64(encode_png(picture->image())) + "\">";
  });
  return "<h2>The plate on the scan</h2><div class=\"pictures\">" + pictures[0] + pictures[1] + "</div>";
}

std::string report_html(const nlohmann::json& report, const std::string& view, const std::string& pictures) {
  const auto& plate = report["plate"];
  const auto& cleft = report["cleft"];
  const double thickness_wanted = report["parameters"]["thickness_mm"].get<double>();
  std::string html =
      "<!doctype html><html><head><meta charset=\"utf-8\"><title>cleftplate report</title><style>"
      "body{font-family:sans-serif;margin:2em;max-width:1100px}h1{margin-bottom:0.2em}"
      "table{border-collapse:collapse;margin:0.5em 0 1.5em}th,td{padding:0.25em 0.8em;text-align:left;border-bottom:1px solid #ddd}"
      ".ok{color:#070;font-weight:bold}.bad{color:#b00;font-weight:bold}#view{width:100%;height:560px;border:1px solid #ccc}"
      "#legend{margin:0.5em 0}#legend canvas{width:300px;height:14px;vertical-align:middle;margin:0 0.5em}"
      ".pictures img{width:48%;margin:0.5%}.columns{display:flex;gap:2em;flex-wrap:wrap}"
      "@media print{#interactive{display:none}}</style></head><body>";
  html += "<h1>cleftplate: plate design</h1>";
  const bool printable = plate["printable"].get<bool>();
  html += std::string("<p class=\"") + (printable ? "ok\">Printable" : "bad\">NOT printable") + "</p>";

  // Diagnosis.
  std::string diagnosis = cleft["type"].get<std::string>();
  if (cleft["side"].is_string()) diagnosis += " " + cleft["side"].get<std::string>();
  std::string confidence = cleft["confidence"].is_number() ? number(100 * cleft["confidence"].get<double>(), "%.1f%%") : "given";
  html += "<div class=\"columns\"><div><h2>Cleft</h2><table>" + row("type and side", diagnosis) +
          row("confidence", confidence) + row("from", cleft["source"].get<std::string>());
  if (cleft.contains("probabilities"))
    for (const auto& [name, p] : cleft["probabilities"].items()) html += row("  " + name, number(100 * p.get<double>(), "%.1f%%"));
  html += "</table></div>";

  // Checks.
  const auto& t = plate["thickness_mm"];
  const auto& fit = plate["fit_mm"];
  html += "<div><h2>Checks</h2><table>";
  html += row("closed", plate["closed"].get<bool>() ? "yes" : "no", plate["closed"].get<bool>());
  html += row("manifold", plate["manifold"].get<bool>() ? "yes" : "no", plate["manifold"].get<bool>());
  const int crossings = plate["self_intersections"].get<int>();
  html += row("self-intersections", std::to_string(crossings), crossings == 0);
  if (t.is_object() && t.contains("median") && t.contains("p5")) {
    const double p5 = t["p5"].get<double>(), median = t["median"].get<double>();
    html += row("thickness p5 / median", number(p5) + " / " + number(median) + " mm (asked " + number(thickness_wanted) + ")",
                p5 >= 0.85 * thickness_wanted && std::abs(median - thickness_wanted) <= 0.1 * thickness_wanted);
  }
  const double fit_median = fit["median"].get<double>(), fit_p95 = fit["p95"].get<double>();
  html += row("ridge fit median / p95", number(fit_median) + " / " + number(fit_p95) + " mm", fit_median <= 0.1);
  html += row("deepest penetration", number(fit["max_penetration"].get<double>()) + " mm");
  html += row("printable", printable ? "yes" : "no", printable);
  for (const auto& p : plate["problems"]) html += row("problem", p.get<std::string>(), 0);
  for (const auto& w : report["warnings"]) html += row("warning", w.get<std::string>(), 0);
  html += "</table></div></div>";

  html += "<div id=\"interactive\"><h2>3D view</h2><p id=\"controls\">"
          "<label><input type=\"radio\" name=\"mode\" value=\"plate\" checked> plate</label> "
          "<label><input type=\"radio\" name=\"mode\" value=\"fit\"> fit map</label> "
          "<label><input type=\"radio\" name=\"mode\" value=\"thickness\"> thickness map</label> &nbsp; "
          "<label><input type=\"checkbox\" id=\"show-scan\" checked> scan</label> "
          "<label><input type=\"checkbox\" id=\"show-landmarks\" checked> landmarks</label> "
          "&nbsp; (drag to turn, wheel to zoom)</p>"
          "<div id=\"legend\" style=\"display:none\"><span class=\"what\"></span>: <span class=\"lo\"></span>"
          "<canvas width=\"300\" height=\"14\"></canvas><span class=\"hi\"></span></div><div id=\"view\"></div></div>";
  html += "<script type=\"application/json\" id=\"report-data\">" + view + "</script>";
  html += "<script>" + three_js() + "</script><script>" + kViewer + "</script>";

  html += pictures;

  // Parameters, landmarks, timings.
  html += "<div class=\"columns\"><div><h2>Parameters</h2><table>";
  for (const auto& [name, v] : report["parameters"].items()) {
    if (!v.is_object()) {
      html += row(name, v.dump());
      continue;
    }
    // A group of parameters (the nasal stent's): one row each, under the group's name.
    for (const auto& [part, w] : v.items()) html += row(name + "." + part, w.dump());
  }
  html += "</table></div><div><h2>Stage timings</h2><table>";
  for (const auto& [name, v] : report["timings_s"].items()) html += row(name, number(v.get<double>()) + " s");
  html += "</table></div><div><h2>Landmarks</h2><table>";
  for (const auto& [name, p] : report["landmarks"].items())
    html += row(name, number(p[0].get<double>()) + ", " + number(p[1].get<double>()) + ", " + number(p[2].get<double>()));
  html += "</table></div></div>";
  html += "<h2>report.json</h2><pre>" + escape(report.dump(2)) + "</pre></body></html>\n";
  return html;
}

}  // namespace cleftplate::app
