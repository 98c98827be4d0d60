// Scores (semsuper eval and the tracker's summaries) against numbers worked out by hand: a
// Fortran-ordered (F, P, 2) ground truth with invisible entries, a CSV prediction with a missing
// entry; per-class F1 and Hausdorff distances of shapes whose answers are known.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "semsuper/eval/metrics.h"
#include "semsuper/io/tracks.h"

using namespace semsuper;
namespace fs = std::filesystem;

namespace {
const fs::path kData = SEMSUPER_TEST_DATA_DIR;

io::Tracks fixture_gt() {
  io::TrackReadOptions o;
  o.frame_ids_file = kData / "tracks/frame_ids.npy";
  return io::read_tracks(kData / "tracks/tracks_fp2_fortran.npy", o);
}

// Ground truth (make_fixtures.py), frames 0, 10, 20: p0 (10,20) (11,21) (12,22); p1 (30,40)
// - (32,42); p2 - (51,61) (52,62). Scored: p0 at 10 and 20, p1 at 20, p2 at 20.
io::Tracks hand_prediction() {
  const auto file = fs::temp_directory_path() /
                    ("semsuper-eval-" + std::to_string(std::random_device{}()) + ".csv");
  std::ofstream(file) << "frame,point,x,y,visible\n"
                         "0,0,10,20,1\n0,1,30,40,1\n0,2,0,0,0\n"
                         "10,0,14,25,1\n10,1,0,0,0\n10,2,51,61,1\n"   // p0: (3, 4) off -> 5
                         "20,0,12,23,1\n20,1,38,50,1\n20,2,0,0,0\n";  // 1, (6, 8) -> 10, missing
  auto t = io::read_tracks(file);
  fs::remove(file);
  return t;
}
}  // namespace

TEST_CASE("eval: reprojection error of a (F,P,2) Fortran ground truth equals the hand count",
          "[eval]") {
  const auto gt = fixture_gt();
  const auto pred = hand_prediction();
  REQUIRE(gt.point_count == 3);
  const std::vector<double> errors = {5.0, 1.0, 10.0};  // by hand, see above
  const double mean = (5.0 + 1.0 + 10.0) / 3.0;
  double var = 0;
  for (double e : errors) var += (e - mean) * (e - mean);
  const auto all = eval::reprojection_error(gt, pred);
  CHECK(all.count == 3);
  CHECK(all.mean == Approx(mean));
  CHECK(all.stddev == Approx(std::sqrt(var / 3)));
  CHECK(eval::missing_predictions(gt, pred) == 1);

  const std::vector<bool> only_p0 = {true, false, false};
  const auto p0 = eval::reprojection_error(gt, pred, &only_p0);
  CHECK(p0.count == 2);
  CHECK(p0.mean == Approx(3.0));
  CHECK(p0.stddev == Approx(2.0));

  std::vector<std::size_t> counts;
  const auto per_frame = eval::per_frame_reprojection_error(gt, pred, &counts);
  CHECK(counts == std::vector<std::size_t>{0, 1, 2});
  CHECK(per_frame[1] == Approx(5.0));
  CHECK(per_frame[2] == Approx(5.5));

  const auto per_point = eval::per_point_reprojection_error(gt, pred);
  CHECK(per_point[0].mean == Approx(3.0));
  CHECK(per_point[1].mean == Approx(10.0));
  CHECK(per_point[2].count == 0);

  // A perfect prediction scores 0; the ground truth's own invisible (0, 0) entries are not
  // mistaken for missing predictions.
  const auto self = eval::reprojection_error(gt, gt);
  CHECK(self.count == 4);
  CHECK(self.mean == 0.0);
  CHECK(eval::missing_predictions(gt, gt) == 0);
}

TEST_CASE("eval: --include-first-frame scores each point's first visible entry too (hand count)",
          "[eval]") {
  const auto gt = fixture_gt();
  const auto pred = hand_prediction();
  eval::ScoreRule every;
  every.include_first_frame = true;
  // By hand: p0 at 0 (exact: 0), 10 (5), 20 (1); p1 at 0 (0), 20 (10); p2 at 10 (exact: 0),
  // 20 (missing). Six scored, one missing.
  const auto all = eval::reprojection_error(gt, pred, nullptr, every);
  CHECK(all.count == 6);
  CHECK(all.mean == Approx(16.0 / 6.0));
  CHECK(eval::missing_predictions(gt, pred, every) == 1);
  std::vector<std::size_t> counts;
  const auto per_frame = eval::per_frame_reprojection_error(gt, pred, &counts, nullptr, every);
  CHECK(counts == std::vector<std::size_t>{2, 2, 2});
  CHECK(per_frame[0] == Approx(0.0));
  CHECK(per_frame[1] == Approx(2.5));
  CHECK(per_frame[2] == Approx(5.5));
  const auto per_point = eval::per_point_reprojection_error(gt, pred, every);
  CHECK(per_point[0].count == 3);
  CHECK(per_point[0].mean == Approx(2.0));
  CHECK(per_point[2].count == 1);
  CHECK(eval::reprojection_error(gt, gt, nullptr, every).count == 7);  // every visible entry
  // The default is unchanged: the first visible entry of each point is not scored.
  CHECK(eval::reprojection_error(gt, pred).count == 3);
  CHECK(std::string(every.describe()) != eval::ScoreRule{}.describe());
}

TEST_CASE("eval: F1 and Hausdorff of shifted squares, and exact distances", "[eval]") {
  const std::uint32_t w = 40, h = 30;
  std::vector<std::uint8_t> gt(w * h, 0), pred(w * h, 0);
  for (std::uint32_t y = 5; y < 15; ++y)
    for (std::uint32_t x = 5; x < 15; ++x) {
      gt[y * w + x] = 1;
      pred[y * w + x + 3] = 1;  // 3 px to the right
    }
  pred[25 * w + 35] = 2;  // a class the ground truth lacks
  eval::SegmentationScorer scorer(3);
  scorer.add(gt, pred, w, h);
  const auto s = scorer.scores();
  // Class 1: overlap 7 x 10 of two 100-pixel squares: F1 = 2*70 / (200) = 0.7; Hausdorff 3.
  CHECK(s[1].true_positive == 70);
  CHECK(s[1].f1 == Approx(0.7));
  CHECK(s[1].hausdorff_mean_px == Approx(3.0));
  CHECK(s[1].hausdorff95_mean_px <= 3.0);
  CHECK(s[1].frames_both == 1);
  CHECK(s[2].frames_one_only == 1);
  CHECK(s[2].f1 == 0.0);
  // Background: everything but the two squares and the dot.
  CHECK(s[0].f1 > 0.9);

  // distances_to is exact Euclidean: against brute force on random masks.
  std::mt19937 rng(3);
  std::vector<std::uint8_t> a(w * h), b(w * h);
  for (auto& v : a) v = rng() % 5 == 0;
  for (auto& v : b) v = rng() % 40 == 0;
  const auto d = eval::distances_to(a, b, w, h);
  std::size_t k = 0;
  double worst = 0;
  for (std::uint32_t i = 0; i < w * h; ++i) {
    if (!a[i]) continue;
    double best = 1e9;
    for (std::uint32_t j = 0; j < w * h; ++j)
      if (b[j])
        best = std::min(best,
                        std::hypot(double(i % w) - double(j % w), double(i / w) - double(j / w)));
    worst = std::max(worst, std::abs(best - d[k++]));
  }
  CHECK(k == d.size());
  CHECK(worst < 1e-3);
}
