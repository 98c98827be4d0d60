// semsuper tools: the tool half alone (no Vulkan device): the particle filter over a dataset's
// kinematics against its segmentation, tools.json. And `semsuper eval --tools GT PRED`.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "progress.h"
#include "semsuper/eval/tool_metrics.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "tool_tracking.h"

namespace semsuper::tools {

io::DatasetOptions dataset_options_from(const cli::Args& args);
std::vector<cli::Option> dataset_options();

namespace {

namespace fs = std::filesystem;

std::string mean_std(const eval::ErrorStats& s) {
  if (!s.count) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f(%.2f)", s.mean, s.stddev);
  return buf;
}

int run_tools(const cli::Args& args) {
  if (args.positionals().size() != 1) throw cli::UsageError("expected one dataset folder");
  const auto out = args.get("out");
  if (!out) throw cli::UsageError("--out DIR is required");
  const auto params = tool_params_from(args);
  const auto dataset = io::Dataset::open(args.positionals()[0], dataset_options_from(args));
  auto run = tool_run_for(dataset, params);
  if (!run)
    throw io::IoError(dataset.root() / "kinematics",
                      "no joints.csv: the dataset has no kinematics (docs/formats.md)");
  std::printf("semsuper tools: %s, %zu frames, tool %s (%s)\n", dataset.root().c_str(),
              dataset.frame_count(), run->kinematics().model.name.c_str(),
              run->kinematics().model_file.c_str());
  Progress progress("tools", static_cast<std::uint32_t>(dataset.frame_count()));
  for (std::size_t i = 0; i < dataset.frame_count(); ++i) {
    run->frame(dataset.load(i));
    progress.update(static_cast<std::uint32_t>(i + 1));
  }
  fs::create_directories(*out);
  tool::write_tool_track(fs::path(*out) / "tools.json", run->track());
  std::printf("  tools                %s\n  outputs              %s/tools.json\n",
              run->summary().c_str(), out->c_str());
  const auto gt_file = dataset.root() / "ground_truth" / "tools.json";
  if (fs::exists(gt_file)) {
    const auto gt = tool::read_tool_track(gt_file);
    for (const char* e : {"filtered", "raw"}) {
      const auto s = eval::score_tool_tips(gt, run->track(), e);
      std::printf("  tip error %-9s %s mm, %s px (%zu frames with the tool in view)\n", e,
                  mean_std(s.mm).c_str(), mean_std(s.px).c_str(), s.mm.count);
    }
  }
  return cli::kOk;
}

}  // namespace

int run_tool_eval(const cli::Args& args) {
  const auto& pos = args.positionals();
  if (pos.size() != 2) throw cli::UsageError("--tools needs GT and PRED (tools.json files)");
  const auto gt = tool::read_tool_track(pos[0]);
  const auto pred = tool::read_tool_track(pos[1]);
  std::vector<std::string> names;
  for (const auto& f : pred.frames)
    for (const auto& [n, p] : f.estimates)
      if (std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  std::printf("semsuper eval --tools: %zu ground-truth frames, tool %s\n", gt.frames.size(),
              gt.tool.c_str());
  std::printf("  %-10s %-16s %-16s %-22s %-22s %s\n", "estimate", "tip mm", "tip px",
              "after return mm", "after return px", "frames");
  nlohmann::ordered_json summary;
  std::vector<eval::ToolTipScore> scores;
  for (const auto& n : names) {
    scores.push_back(eval::score_tool_tips(gt, pred, n));
    const auto& s = scores.back();
    std::printf("  %-10s %-16s %-16s %-22s %-22s %zu (%zu missing)\n", n.c_str(),
                mean_std(s.mm).c_str(), mean_std(s.px).c_str(), mean_std(s.mm_after_return).c_str(),
                mean_std(s.px_after_return).c_str(), s.mm.count, s.missing);
    auto stat = [](const eval::ErrorStats& e) {
      return nlohmann::ordered_json{
          {"mean", std::isfinite(e.mean) ? nlohmann::json(e.mean) : nullptr},
          {"std", std::isfinite(e.stddev) ? nlohmann::json(e.stddev) : nullptr},
          {"count", e.count}};
    };
    summary[n] = {{"tip_mm", stat(s.mm)},
                  {"tip_px", stat(s.px)},
                  {"after_return_mm", stat(s.mm_after_return)},
                  {"after_return_px", stat(s.px_after_return)},
                  {"missing", s.missing}};
  }
  if (const auto out = args.get("out")) {
    const fs::path dir = *out;
    fs::create_directories(dir);
    io::write_text_file(dir / "tools_summary.json", summary.dump(2) + "\n");
    std::string csv = "frame,visible";
    for (const auto& n : names) csv += "," + n + "_mm," + n + "_px";
    csv += "\n";
    for (std::size_t k = 0; k < scores.front().frames.size(); ++k) {
      const auto& f = scores.front().frames[k];
      csv += std::to_string(f.frame) + "," + (f.visible ? "1" : "0");
      for (const auto& s : scores) {
        char buf[64];
        if (k < s.frames.size() && s.frames[k].frame == f.frame)
          std::snprintf(buf, sizeof buf, ",%.4f,%.3f", s.frames[k].mm, s.frames[k].px);
        else
          std::snprintf(buf, sizeof buf, ",,");
        csv += buf;
      }
      csv += "\n";
    }
    io::write_text_file(dir / "tools_per_frame.csv", csv);
    std::printf("  outputs in %s: tools_summary.json, tools_per_frame.csv\n", dir.c_str());
  }
  return cli::kOk;
}

Command tools_command() {
  std::vector<cli::Option> options = {{"out", "DIR", "write tools.json here", ""}};
  for (auto& o : tool_options()) options.push_back(o);
  for (auto& o : dataset_options()) options.push_back(o);
  return {{"tools", "track the surgical tool: kinematics corrected against the segmentation",
           "semsuper tools DATA --out DIR [--tool-particles N] [--tool-seed N]",
           "Runs the tool half alone (on the host, no Vulkan device): for every frame, the "
           "particle filter corrects the robot's reported kinematics (kinematics/: tool.yaml, "
           "joints.csv, hand_eye.json) against the tool class of the segmentation and the depth "
           "at tool pixels, and writes tools.json (per frame every joint frame and the tip in the "
           "camera frame, filtered and raw, the filter's spread and time). `semsuper track` does "
           "the same beside the tissue when the dataset has kinematics. With a synthetic "
           "dataset's ground_truth/tools.json the tip errors are printed; semsuper eval --tools "
           "scores any two tools.json files. Method and measurements: docs/tools.md.",
           options, 1},
          run_tools};
}

}  // namespace semsuper::tools
