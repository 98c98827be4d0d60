// The track evaluation's report, shared by `semsuper eval` and `semsuper demo`.
#pragma once
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "semsuper/eval/metrics.h"
#include "semsuper/io/tracks.h"

namespace semsuper::tools {

/// Prints the error table (all points, near boundaries when `near` is non-empty, missing
/// predictions) and, with `out`, writes summary.json, per_frame.csv, per_frame.png (one curve per
/// prediction) and per_point.csv there. `rule` says which entries are scored; it is printed.
/// Returns, per prediction that scored nothing, one line saying why (empty: every one scored);
/// its scores are printed as "nothing scored" and written as null.
std::vector<std::string> evaluate_tracks(
    const io::Tracks& gt, const std::string& gt_name, const std::vector<io::Tracks>& preds,
    const std::vector<std::string>& files, const std::vector<std::string>& names,
    const std::vector<bool>& near, const std::string& near_rule,
    const std::optional<std::filesystem::path>& out, const eval::ScoreRule& rule = {});

}  // namespace semsuper::tools
