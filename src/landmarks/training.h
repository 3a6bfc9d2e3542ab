#pragma once
// Training of the two-stage landmark network, on phantoms of every cleft type and scan style or
// on a folder of annotated scans.
#include "anatomy/phantom.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace cleftplate {

struct TrainingOptions {
  std::uint64_t seed = 1;        // phantoms, data order, initial weights, dropout
  int train_scans = 480;         // phantoms generated for training
  int validation_scans = 40;     // phantoms (other seeds) for the per-epoch validation error
  int epochs = 16;
  double learning_rate = 1e-3;   // Adam, halved every `halving_epochs`
  int halving_epochs = 5;
  int width = 64;                // DiffusionNet channels
  int blocks = 4;                // DiffusionNet blocks
  int local_width = 32;          // channels of the local stage's network; 0: no local stage
  int local_blocks = 4;
  double dropout = 0.1;
  double target_sigma = 2.0;     // mm: width of the probability maps around each landmark
  // Phantom families, taken in turn (each diagnosis gets every family), and the fraction of
  // phantoms moved by a random smooth warp with anisotropic scale (random_warp).
  std::vector<PhantomFamily> families = {PhantomFamily::Heightfield};
  double warp_fraction = 0;
  int min_triangles = 40000;     // phantom scan sizes, drawn uniformly
  int max_triangles = 120000;
  int threads = 2;               // data generation and torch
  std::string output;            // the trained weights
  std::string checkpoint;        // written after every epoch; "" = output + ".checkpoint"
  bool resume = false;           // continue from the checkpoint
  std::string data_folder;       // scans with landmark files (NAME.stl + NAME.json) instead of phantoms
  std::string validation_folder; // with data_folder: annotated scans to validate on (else every fifth of data_folder)
  int mixed_phantoms = 0;        // with data_folder: phantoms trained on beside it, so that nothing is forgotten
  std::string fine_tune_from;    // weights to start from (their shape, not width/blocks); "" = random
  std::function<void(const std::string&)> progress;  // one line per event
};

struct TrainingSummary {
  int epochs = 0;
  int resumed_after = 0;      // epochs already done in the checkpoint this run resumed from
  double stage1_error = 0;    // mean landmark error on the validation scans, mm
  double stage2_error = 0;
  double local_error = 0;     // after the local stage (stage 2's when there is none)
  double type_accuracy = 0;   // stage 2, fraction
  double seconds = 0;
  // Fine-tuning: the same on the validation scans before the first step (negative otherwise).
  double before_local_error = -1, before_stage2_error = -1, before_type_accuracy = -1;
};

/// Trains, writes `output` (atomically) and returns the last validation numbers. Deterministic
/// for a seed, a thread count and a machine. Throws InputError for unusable options or data.
TrainingSummary train_landmark_network(const TrainingOptions& options);

/// The phantom options of training scan `index`: a uniform mix of the five diagnoses, casts and
/// intraoral scans (holes, sparse buccal), noise, random pose and size.
PhantomOptions training_phantom_options(std::uint64_t seed, int index, int min_triangles, int max_triangles,
                                        PhantomFamily family = PhantomFamily::Heightfield);
/// The family of phantom `index` when `families` are taken in turn: in blocks of one of each
/// diagnosis, so that every diagnosis gets every family.
PhantomFamily training_family(const std::vector<PhantomFamily>& families, int index);
/// Whether phantom `index` of seed `seed` is warped, for a warp fraction.
bool training_warp(std::uint64_t seed, double fraction);

/// Seeds of phantoms: training scans use training_seed(seed, i); validation scans a disjoint
/// range; held-out evaluation another.
std::uint64_t training_seed(std::uint64_t seed, int index);
std::uint64_t validation_seed(std::uint64_t seed, int index);
std::uint64_t held_out_seed(int index);

}  // namespace cleftplate
