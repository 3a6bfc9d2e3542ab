// Confidence against accuracy, from the per-scan lines that landmark_accuracy --calibration
// writes: a table per file (ten bins of confidence: how many scans, their mean confidence, the
// fraction whose type and side were right), the expected calibration error, and a reliability
// diagram as a PNG (one colour per file, the diagonal is perfect calibration).
//
//   reliability OUT.png FILE.csv [FILE.csv ...]
//
// Both the reported confidence and the network's own (column network_confidence) are tabulated.
#include "app/render.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {
using namespace cleftplate;

struct Row {
  double confidence, network_confidence;
  bool right;
};

std::vector<Row> read_rows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);  // header
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string f[8];
    for (auto& x : f) std::getline(fields, x, ',');
    rows.push_back({std::stod(f[3]), std::stod(f[4]), f[5] == "1"});
  }
  return rows;
}

struct Bin {
  int n = 0;
  double confidence = 0, right = 0;
};

std::array<Bin, 10> bins_of(const std::vector<Row>& rows, bool network) {
  std::array<Bin, 10> bins{};
  for (const Row& r : rows) {
    const double c = network ? r.network_confidence : r.confidence;
    Bin& b = bins[std::min(9, static_cast<int>(c * 10))];
    ++b.n;
    b.confidence += c;
    b.right += r.right;
  }
  return bins;
}

void fill(Image& image, int x0, int y0, int x1, int y1, std::array<unsigned char, 3> colour) {
  for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) image.pixels[static_cast<size_t>(y) * image.width + x] = colour;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: reliability OUT.png FILE.csv [FILE.csv ...]\n");
    return 2;
  }
  const int size = 600, margin = 50, plot = size - 2 * margin;
  Image image{size, size, std::vector<std::array<unsigned char, 3>>(size * size, {255, 255, 255})};
  fill(image, margin, margin, margin + plot, margin + plot, {245, 245, 245});
  for (int k = 0; k <= plot; ++k) {  // the diagonal
    const int x = margin + k, y = margin + plot - k;
    fill(image, x - 1, y - 1, x + 1, y + 1, {120, 120, 120});
  }
  const std::array<std::array<unsigned char, 3>, 4> colours = {{{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}}};
  const int files = argc - 2;
  for (int f = 0; f < files; ++f) {
    const std::vector<Row> rows = read_rows(argv[f + 2]);
    for (bool network : {false, true}) {
      const auto bins = bins_of(rows, network);
      double ece = 0;
      std::printf("\n%s, %s confidence (%zu scans)\n| confidence | scans | mean confidence | type and side right |\n|---|---|---|---|\n",
                  argv[f + 2], network ? "the network's own" : "the reported (tempered)", rows.size());
      for (int b = 0; b < 10; ++b) {
        if (bins[b].n == 0) continue;
        const double mean = bins[b].confidence / bins[b].n, accuracy = bins[b].right / bins[b].n;
        ece += bins[b].n * std::abs(mean - accuracy) / rows.size();
        std::printf("| %.1f–%.1f | %d | %.2f | %.0f%% |\n", b / 10.0, (b + 1) / 10.0, bins[b].n, mean, 100 * accuracy);
        if (network) continue;  // the picture shows the reported confidence
        // A bar per bin and file, side by side within the bin.
        const int width = plot / 10 / files;
        const int x0 = margin + b * plot / 10 + f * width, y0 = margin + plot - static_cast<int>(accuracy * plot);
        fill(image, x0 + 2, y0, x0 + width - 2, margin + plot, colours[f % colours.size()]);
        const int ym = margin + plot - static_cast<int>(mean * plot);  // the bin's mean confidence
        fill(image, x0 + 2, ym - 2, x0 + width - 2, ym + 2, {0, 0, 0});
      }
      std::printf("expected calibration error: %.3f\n", ece);
    }
  }
  write_png(image, argv[1]);
  std::printf("\n%s: bars are the accuracy per bin of reported confidence (one colour per file, in the order given), black "
              "marks the bin's mean confidence, grey the diagonal\n",
              argv[1]);
  return 0;
}
