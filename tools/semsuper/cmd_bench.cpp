// semsuper bench: time a synthetic preset, the ablation over seeds, merged ablations, scaling.
#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <tuple>

#include "commands.h"
#include "progress.h"
#include "render_output.h"
#include "run_folder.h"
#include "run_report.h"
#include "segmentation_options.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json.h"
#include "semsuper/io/json_writer.h"
#include "semsuper/io/ply.h"
#include "semsuper/synth/synth.h"
#include "stereo_options.h"
#include "tool_tracking.h"
#include "track_input.h"
#include "tracking.h"

namespace semsuper::tools {

namespace {

// Timed runs read each frame before tracking it, not beside: the stage timings are the
// tracker's alone (the synthetic scene renders on the host).
TrackingControl timed_control() {
  TrackingControl control;
  control.prefetch = false;
  return control;
}

namespace fs = std::filesystem;

// One row of the ablation: a method preset with some terms switched. `id` names it in --rows.
struct AblationRow {
  std::string id, name;
  bool morph = false, render = false;
  tracker::TrackerParams params;
};

std::vector<AblationRow> ablation_rows() {
  using tracker::method_preset;
  // The paper's rows: its methods as published, without the flow term semantic-super adds.
  auto paper = [](const char* name) {
    auto p = method_preset(name);
    p.flow.weight = 0;
    return p;
  };
  std::vector<AblationRow> rows;
  rows.push_back({"super", "SuPer", false, false, method_preset("super")});
  auto super_morph = method_preset("super");
  super_morph.semantic.morph_weight = tracker::kPresetMorphWeight;
  rows.push_back({"super-morph", "SuPer + morph", true, false, super_morph});
  rows.push_back(
      {"nosoftlabel", "NoSoftLabel-Semantic-SuPer", true, false, method_preset("nosoftlabel")});
  auto no_morph = paper("semantic-super");
  no_morph.semantic.morph_weight = 0;
  rows.push_back({"semantic-no-morph", "Semantic-SuPer", false, false, no_morph});
  auto no_jsd = paper("semantic-super");
  no_jsd.semantic.icp = tracker::SemanticIcp::none;
  rows.push_back({"semantic-no-jsd", "Semantic-SuPer without JSD-ICP", true, false, no_jsd});
  rows.push_back({"semantic", "Semantic-SuPer", true, false, paper("semantic-super")});
  // Beyond the paper: the optical-flow correspondence term (FlowParams), the preset's default.
  rows.push_back(
      {"semantic-flow", "Semantic-SuPer + flow", true, false, method_preset("semantic-super")});
  // Paper Table II: the render loss on top.
  auto super_render = method_preset("super");
  super_render.render.weight = tracker::kPresetRenderWeight;
  rows.push_back({"super-render", "SuPer + render", false, true, super_render});
  auto full = paper("semantic-super");
  full.render.weight = tracker::kPresetRenderWeight;
  rows.push_back({"semantic-render", "Semantic-SuPer", true, true, full});
  return rows;
}

std::string row_ids() {
  std::string ids;
  for (const auto& r : ablation_rows()) ids += (ids.empty() ? "" : ",") + r.id;
  return ids;
}

std::vector<std::string> split_list(const std::string& list) {
  std::vector<std::string> out;
  for (std::size_t a = 0; a <= list.size();) {
    const std::size_t b = std::min(list.find(',', a), list.size());
    if (b > a) out.push_back(list.substr(a, b - a));
    a = b + 1;
  }
  return out;
}

std::string mean_std(const ErrorStats& e) {
  if (e.count == 0) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f(%.2f)", e.mean, e.stddev);
  return buf;
}

// One row on one scene: what ablation.json holds per result, and what `bench merge` reads back.
struct AblationResult {
  std::string scene, row;  ///< row: AblationRow::id
  std::uint32_t seed = 0;  ///< the synthetic scene's seed (its noise and segmentation errors)
  std::uint64_t frames = 0;
  ErrorStats all, near, no_motion_all, no_motion_near;
  double median_frame_ms = 0;
};

struct AblationReport {
  std::string device, segmentation;
  double near_boundary_px = kNearBoundaryPx;
  std::vector<AblationResult> results;
};

void write_stats(io::JsonWriter& j, const std::string& prefix, const ErrorStats& e) {
  j.key(prefix + "_mean").value(e.count ? e.mean : std::nan(""));
  j.key(prefix + "_std").value(e.count ? e.stddev : std::nan(""));
  j.key(prefix + "_count").value(static_cast<std::uint64_t>(e.count));
}

ErrorStats read_stats(const io::JsonValue& v, const std::string& prefix) {
  ErrorStats e;
  e.count = static_cast<std::size_t>(v.at(prefix + "_count").as_int(prefix + "_count", 0));
  if (e.count) {
    e.mean = v.at(prefix + "_mean").as_number(prefix + "_mean");
    e.stddev = v.at(prefix + "_std").as_number(prefix + "_std");
  }
  return e;
}

// Runs of one row on one scene (one per seed): the mean of their means, and their range.
struct RowSummary {
  std::size_t runs = 0;
  double mean = std::nan(""), min = std::nan(""), max = std::nan("");
};
RowSummary summarise(const std::vector<const AblationResult*>& runs, bool near) {
  RowSummary s;
  double sum = 0;
  for (const auto* r : runs) {
    const ErrorStats& e = near ? r->near : r->all;
    if (!e.count) continue;
    ++s.runs;
    sum += e.mean;
    s.min = std::isnan(s.min) ? e.mean : std::min(s.min, e.mean);
    s.max = std::isnan(s.max) ? e.mean : std::max(s.max, e.mean);
  }
  if (s.runs) s.mean = sum / static_cast<double>(s.runs);
  return s;
}

// A table cell: mean(std) for one run; for several, the mean of the runs' means and their
// range.
std::string cell(const std::vector<const AblationResult*>& runs, bool near) {
  if (runs.size() == 1) return mean_std(near ? runs[0]->near : runs[0]->all);
  const RowSummary s = summarise(runs, near);
  if (!s.runs) return "-";
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.2f [%.2f-%.2f]", s.mean, s.min, s.max);
  return buf;
}

// ablation.json and the Markdown table beside it (.md): rows in the table's order, scenes in the
// order they first appear, seeds in the order run; a row not run on a scene is "n/a". With
// several seeds per scene a cell is the mean of the runs' means and their range, and the JSON
// has a summary per row and scene.
void write_ablation(const fs::path& out, const AblationReport& report) {
  const auto rows = ablation_rows();
  std::vector<std::string> scenes;
  for (const auto& r : report.results)
    if (std::find(scenes.begin(), scenes.end(), r.scene) == scenes.end()) scenes.push_back(r.scene);
  const auto find = [&](const std::string& scene, const std::string& row) {
    std::vector<const AblationResult*> hits;
    for (const auto& r : report.results)
      if (r.scene == scene && r.row == row) hits.push_back(&r);
    return hits;
  };
  io::JsonWriter j;
  j.begin_object().key("device").value(report.device);
  j.key("segmentation").value(report.segmentation);
  j.key("near_boundary_px").value(report.near_boundary_px);
  j.key("results").begin_array();
  bool several = false;
  for (const auto& scene : scenes)
    for (const auto& row : rows) {
      const auto hits = find(scene, row.id);
      several = several || hits.size() > 1;
      for (const auto* r : hits) {
        j.begin_object().key("scene").value(scene).key("frames").value(r->frames);
        j.key("seed").value(static_cast<std::uint64_t>(r->seed));
        j.key("row").value(row.id).key("method").value(row.name).key("morph").value(row.morph);
        j.key("render").value(row.render);
        write_stats(j, "all", r->all);
        write_stats(j, "near", r->near);
        write_stats(j, "no_motion_all", r->no_motion_all);
        write_stats(j, "no_motion_near", r->no_motion_near);
        j.key("median_frame_ms").value(r->median_frame_ms);
        j.end_object();
      }
    }
  j.end_array();
  if (several) {  // per row and scene over its seeds
    j.key("summary").begin_array();
    for (const auto& scene : scenes)
      for (const auto& row : rows) {
        const auto hits = find(scene, row.id);
        if (hits.empty()) continue;
        j.begin_object().key("scene").value(scene).key("row").value(row.id);
        j.key("runs").value(static_cast<std::uint64_t>(hits.size()));
        for (const bool near : {false, true}) {
          const RowSummary s = summarise(hits, near);
          const std::string k = near ? "near" : "all";
          j.key(k + "_mean_of_means").value(s.mean);
          j.key(k + "_min").value(s.min).key(k + "_max").value(s.max);
        }
        j.end_object();
      }
    j.end_array();
  }
  j.end_object();
  io::write_text_file(out, j.str() + "\n");

  std::string md = "| method | L_morph | L_render |";
  std::string rule = "|---|---|---|";
  for (const auto& s : scenes) {
    md += " " + s + " (all, near) |";
    rule += "---|";
  }
  md += "\n" + rule + "\n| no motion | | |";
  for (const auto& scene : scenes) {
    const AblationResult* any = nullptr;
    for (const auto& r : report.results)
      if (!any && r.scene == scene) any = &r;
    md += " " + mean_std(any->no_motion_all) + ", " + mean_std(any->no_motion_near) + " |";
  }
  md += "\n";
  for (const auto& row : rows) {
    if (std::none_of(report.results.begin(), report.results.end(),
                     [&](const AblationResult& r) { return r.row == row.id; }))
      continue;
    md += "| " + row.name + " | " + (row.morph ? "yes" : "no") + " | " +
          (row.render ? "yes" : "no") + " |";
    for (const auto& scene : scenes) {
      const auto hits = find(scene, row.id);
      md += hits.empty() ? std::string(" n/a |")
                         : " " + cell(hits, false) + ", " + cell(hits, true) + " |";
    }
    md += "\n";
  }
  if (several)
    md +=
        "\n(Several seeds: the mean of the runs' means [their lowest-highest]; the no-motion "
        "row is the first seed's.)\n";
  auto md_path = out;
  md_path.replace_extension(".md");
  io::write_text_file(md_path, md);
  std::printf("%s\nablation -> %s, %s\n", md.c_str(), out.c_str(), md_path.c_str());
}

// The paper's Tables I-II on the synthetic presets: every row (or those of --rows) on every
// scene, all points and points near boundaries, as JSON and a Markdown table.
int run_ablation(const cli::Args& args) {
  const auto scenes = split_list(args.get_or("presets", "lab,large-deformation"));
  const auto frames = static_cast<std::uint32_t>(args.get_int("frames", 0));
  const bool noisy = args.get_or("segmentation", "noisy") == "noisy";
  auto rows = ablation_rows();
  if (const auto wanted = args.get("rows")) {
    const auto ids = split_list(*wanted);
    for (const auto& id : ids)
      if (std::none_of(rows.begin(), rows.end(), [&](const AblationRow& r) { return r.id == id; }))
        throw cli::UsageError("--rows: unknown row '" + id + "' (rows: " + row_ids() + ")");
    std::erase_if(rows, [&](const AblationRow& r) {
      return std::find(ids.begin(), ids.end(), r.id) == ids.end();
    });
  }
  // The render-loss rows cost ~6x the others on lavapipe (docs/results.md).
  const std::string render_rows = args.get_or("render-rows", "on");
  if (render_rows != "on" && render_rows != "off")
    throw cli::UsageError("--render-rows: '" + render_rows + "' is not on or off");
  if (render_rows == "off") std::erase_if(rows, [](const AblationRow& r) { return r.render; });
  if (rows.empty()) throw cli::UsageError("--rows / --render-rows leave no row to run");
  // The rows are the paper's methods as defined; --set changes a parameter in every row (a
  // sweep over seeds), the options that pick a method or switch terms would redefine the rows.
  for (const auto& o : tracker_options())
    if (o.name != "set" && args.get(o.name))
      throw cli::UsageError("--" + o.name +
                            " does not apply to --ablation (its rows set the method and terms); "
                            "--set KEY=V changes a parameter in every row");
  for (auto& row : rows) row.params = with_sets(row.params, args);
  // Seeds: the synthetic noise and segmentation errors drawn again; a single run of these scenes
  // is chaotic at about 1 px (docs/results.md), so differences need several.
  std::vector<std::uint32_t> seeds;
  for (const auto& item : split_list(args.get_or("seeds", ""))) {
    char* end = nullptr;
    const unsigned long v = std::strtoul(item.c_str(), &end, 10);
    if (*end != '\0' || v == 0 || v > 0xffffffffUL)
      throw cli::UsageError("--seeds: '" + item + "' is not a positive integer");
    seeds.push_back(static_cast<std::uint32_t>(v));
  }
  engine::Context context(context_options(args));
  AblationReport report;
  report.device = context.info().name;
  report.segmentation = noisy ? "noisy" : "clean";
  for (const auto& scene : scenes) {
    std::vector<std::uint32_t> scene_seeds = seeds;
    try {
      if (scene_seeds.empty()) scene_seeds.push_back(synth::preset(scene, noisy).seed);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    for (const std::uint32_t seed : scene_seeds) {
      FrameSource source;
      try {
        source = synth_source(scene, noisy, frames, 0, 0, seed);
      } catch (const std::invalid_argument& e) {
        throw cli::UsageError(e.what());
      }
      for (const auto& row : rows) {
        Progress progress(scene + " (seed " + std::to_string(seed) + "): " + row.name +
                              (row.morph ? ", morph" : ", no morph") +
                              (row.render ? ", render" : ""),
                          static_cast<std::uint32_t>(source.count));
        const auto run = run_tracking(context, source, row.params, [&](std::size_t d, std::size_t) {
          progress.update(static_cast<std::uint32_t>(d));
        });
        throw_if_failed(run);
        report.results.push_back({scene, row.id, seed, static_cast<std::uint64_t>(source.count),
                                  run.error, run.near_boundary_error, run.no_motion_error,
                                  run.near_boundary_no_motion_error, run.median_frame_ms});
        std::printf("  %-20s seed %-3u %-32s morph %-3s  all %s  near %s  %.0f ms/frame\n",
                    scene.c_str(), seed, row.name.c_str(), row.morph ? "yes" : "no",
                    mean_std(run.error).c_str(), mean_std(run.near_boundary_error).c_str(),
                    run.median_frame_ms);
        std::fflush(stdout);  // a row's result is not lost if a long ablation is stopped
      }
    }
  }
  write_ablation(args.get_or("out", "ablation.json"), report);
  return cli::kOk;
}

// `bench merge A.json B.json ... --out ablation.json`: the results of ablations run apart (rows
// or presets split over jobs) as one report. The files must agree on the segmentation; a row
// and scene given twice is an error.
int run_merge(const cli::Args& args) {
  const std::vector<std::string> files(args.positionals().begin() + 1, args.positionals().end());
  if (files.empty()) throw cli::UsageError("merge: expected ablation JSON files to join");
  if (!args.get("out")) throw cli::UsageError("merge: --out FILE is required");
  const auto known = ablation_rows();
  AblationReport report;
  std::vector<std::string> devices;
  std::map<std::tuple<std::string, std::string, std::uint32_t>, std::string>
      seen;  // (scene, row, seed) -> file
  for (const auto& f : files) {
    const auto j = io::read_json(f);
    try {
      const std::string segmentation = j.at("segmentation").as_string("segmentation");
      if (report.segmentation.empty()) report.segmentation = segmentation;
      if (segmentation != report.segmentation)
        throw std::runtime_error("segmentation " + segmentation + ", but " + files.front() +
                                 " has " + report.segmentation);
      const double near = j.at("near_boundary_px").as_number("near_boundary_px");
      if (near != report.near_boundary_px)
        throw std::runtime_error("near_boundary_px differs from " +
                                 std::to_string(kNearBoundaryPx));
      const std::string device = j.at("device").as_string("device");
      if (std::find(devices.begin(), devices.end(), device) == devices.end())
        devices.push_back(device);
      for (const auto& r : j.at("results").as_array("results")) {
        AblationResult a;
        a.scene = r.at("scene").as_string("scene");
        a.row = r.at("row").as_string("row");
        if (const auto* seed = r.find("seed"))  // absent in files written before seeds
          a.seed = static_cast<std::uint32_t>(seed->as_int("seed", 0));
        if (std::none_of(known.begin(), known.end(),
                         [&](const AblationRow& k) { return k.id == a.row; }))
          throw std::runtime_error("unknown row '" + a.row + "'");
        const auto [it, fresh] = seen.try_emplace({a.scene, a.row, a.seed}, f);
        if (!fresh)
          throw std::runtime_error("row " + a.row + " on " + a.scene + " (seed " +
                                   std::to_string(a.seed) + ") is also in " + it->second);
        a.frames = static_cast<std::uint64_t>(r.at("frames").as_int("frames", 0));
        a.all = read_stats(r, "all");
        a.near = read_stats(r, "near");
        a.no_motion_all = read_stats(r, "no_motion_all");
        a.no_motion_near = read_stats(r, "no_motion_near");
        a.median_frame_ms = r.at("median_frame_ms").is_null()
                                ? std::nan("")
                                : r.at("median_frame_ms").as_number("median_frame_ms");
        report.results.push_back(a);
      }
    } catch (const io::IoError&) {
      throw;
    } catch (const std::exception& e) {
      throw io::IoError(f, e.what());
    }
  }
  for (const auto& d : devices) report.device += (report.device.empty() ? "" : ", ") + d;
  write_ablation(*args.get("out"), report);
  return cli::kOk;
}

// A least-squares line y = a + b x and its R^2 (1 when every point lies on it).
struct LineFit {
  double a = 0, b = 0, r2 = 0;
};
LineFit fit_line(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mx += x[i] / n;
    my += y[i] / n;
  }
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
    syy += (y[i] - my) * (y[i] - my);
  }
  LineFit f;
  f.b = sxx > 0 ? sxy / sxx : 0;
  f.a = my - f.b * mx;
  double res = 0;
  for (std::size_t i = 0; i < x.size(); ++i) res += std::pow(y[i] - f.a - f.b * x[i], 2);
  f.r2 = syy > 0 ? 1 - res / syy : 1;
  return f;
}

// `bench --scaling`: the preset tracked at each of --sizes; ms per frame (all, device, host)
// against the surfel count with a line fitted to each, as JSON and a table.
int run_scaling(const cli::Args& args) {
  const auto params = tracker_params_from(args);
  const std::string preset = args.get_or("preset", "lab");
  const auto frames = static_cast<std::uint32_t>(args.get_int("frames", 8));
  const bool noisy = args.get_or("segmentation", "clean") == "noisy";
  std::vector<std::pair<std::uint32_t, std::uint32_t>> sizes;
  for (const auto& item : split_list(args.get_or("sizes", "320x240,640x480,960x720,1280x960"))) {
    unsigned w = 0, h = 0;
    char tail = 0;
    if (std::sscanf(item.c_str(), "%ux%u%c", &w, &h, &tail) != 2 || w < 16 || h < 16)
      throw cli::UsageError("--sizes: '" + item + "' is not WIDTHxHEIGHT (at least 16x16)");
    sizes.emplace_back(w, h);
  }
  if (sizes.size() < 2) throw cli::UsageError("--sizes: a line needs at least two sizes");
  engine::Context context(context_options(args));
  struct Point {
    std::uint32_t width, height;
    double surfels, frame_ms, device_ms, host_ms, dispatches, error_px;
  };
  std::vector<Point> points;
  for (const auto& [w, h] : sizes) {
    FrameSource source;
    try {
      source = synth_source(preset, noisy, frames, w, h);
    } catch (const std::invalid_argument& e) {
      throw cli::UsageError(e.what());
    }
    Progress progress(preset + " " + std::to_string(w) + "x" + std::to_string(h),
                      static_cast<std::uint32_t>(source.count));
    const auto run = run_tracking(
        context, source, params,
        [&](std::size_t d, std::size_t) { progress.update(static_cast<std::uint32_t>(d)); }, {},
        timed_control());
    throw_if_failed(run);
    points.push_back({w, h, run.median_surfels, run.median_frame_ms, run.median_device_ms,
                      run.median_host_ms, run.median_dispatches,
                      run.error.count ? run.error.mean : std::nan("")});
  }
  std::vector<double> x, all, dev, host;
  for (const auto& p : points) {
    x.push_back(p.surfels / 1000.0);
    all.push_back(p.frame_ms);
    dev.push_back(p.device_ms);
    host.push_back(p.host_ms);
  }
  const LineFit f_all = fit_line(x, all), f_dev = fit_line(x, dev), f_host = fit_line(x, host);
  io::JsonWriter j;
  j.begin_object().key("preset").value(preset).key("device").value(context.info().name);
  j.key("segmentation").value(noisy ? "noisy" : "clean");
  j.key("frames").value(static_cast<std::uint64_t>(frames));
  j.key("sizes").begin_array();
  for (const auto& p : points) {
    j.begin_object().key("width").value(static_cast<std::uint64_t>(p.width));
    j.key("height").value(static_cast<std::uint64_t>(p.height));
    j.key("median_surfels").value(p.surfels).key("median_frame_ms").value(p.frame_ms);
    j.key("median_device_ms").value(p.device_ms).key("median_host_ms").value(p.host_ms);
    j.key("median_dispatches").value(p.dispatches).key("error_px").value(p.error_px);
    j.end_object();
  }
  j.end_array();
  j.key("fit").begin_object();
  for (const auto& [name, f] : {std::pair{"frame_ms", f_all}, std::pair{"device_ms", f_dev},
                                std::pair{"host_ms", f_host}}) {
    j.key(name).begin_object().key("ms_at_zero").value(f.a);
    j.key("ms_per_1000_surfels").value(f.b).key("r2").value(f.r2).end_object();
  }
  j.end_object().end_object();
  const std::string out = args.get_or("out", "scaling.json");
  io::write_text_file(out, j.str() + "\n");
  std::printf("semsuper bench --scaling: preset %s, %u frames per size, on %s\n", preset.c_str(),
              frames, context.info().name.c_str());
  std::printf("  %-10s %9s %10s %10s %10s %10s %9s\n", "size", "surfels", "frame ms", "device ms",
              "host ms", "dispatches", "error px");
  for (const auto& p : points)
    std::printf("  %4ux%-5u %9.0f %10.1f %10.1f %10.1f %10.0f %9.2f\n", p.width, p.height,
                p.surfels, p.frame_ms, p.device_ms, p.host_ms, p.dispatches, p.error_px);
  for (const auto& [name, f] :
       {std::pair{"frame", f_all}, std::pair{"device", f_dev}, std::pair{"host", f_host}})
    std::printf("  fit %-7s %.1f ms + %.3f ms per 1000 surfels, R^2 %.3f\n", name, f.a, f.b, f.r2);
  std::printf("-> %s\n", out.c_str());
  return cli::kOk;
}

int run_bench(const cli::Args& args) {
  if (!args.positionals().empty()) {
    if (args.positionals().front() != "merge")
      throw cli::UsageError("unexpected argument '" + args.positionals().front() +
                            "' (the one subcommand is merge)");
    return run_merge(args);
  }
  if (args.flag("ablation")) return run_ablation(args);
  if (args.flag("scaling")) return run_scaling(args);
  if (args.flag("help-params")) {
    std::printf("%s", params_help(args).c_str());
    return cli::kOk;
  }
  const auto params = tracker_params_from(args);
  const std::string preset = args.get_or("preset", "lab");
  const auto frames = static_cast<std::uint32_t>(args.get_int("frames", 30));
  const auto width = static_cast<std::uint32_t>(args.get_int("width", 0));
  const auto height = static_cast<std::uint32_t>(args.get_int("height", 0));
  engine::Context context(context_options(args));
  FrameSource source;
  try {
    source = synth_source(preset, args.get_or("segmentation", "clean") == "noisy", frames, width,
                          height);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  }
  std::printf("semsuper bench: preset %s, %zu frames, %ux%u on %s\n", preset.c_str(), source.count,
              source.camera.width, source.camera.height, context.info().name.c_str());
  Progress progress("bench", static_cast<std::uint32_t>(source.count));
  const auto run = run_tracking(
      context, source, params,
      [&](std::size_t d, std::size_t) { progress.update(static_cast<std::uint32_t>(d)); }, {},
      timed_control());
  throw_if_failed(run);
  const std::string out = args.get_or("out", "bench.json");
  write_run_summary(out, run, method_from(args), context, run.params_used);
  print_run(run);
  double iterations = 0;
  for (std::size_t i = 1; i < run.frames.size(); ++i) iterations += run.frames[i].lm_iterations;
  iterations /= static_cast<double>(std::max<std::size_t>(1, run.frames.size() - 1));
  const auto gpu = [&](const char* k) {
    return run.median_gpu_ms.count(k) ? run.median_gpu_ms.at(k) : 0.0;
  };
  std::printf(
      "bench: %.1f ms/frame (median; device %.1f, host %.1f), %.1f LM iterations/frame, %.0f "
      "dispatches/frame, GPU per frame: preprocess %.1f ms, icp_terms %.1f ms, warp %.1f ms, "
      "fusion %.1f ms, render loss %.1f ms (+ rows %.1f ms); %zu surfels -> %s\n",
      run.median_frame_ms, run.median_device_ms, run.median_host_ms, iterations,
      run.median_dispatches, gpu("preprocess"), gpu("icp_terms"), gpu("warp_surfels"),
      gpu("fusion"), gpu("render_loss"), gpu("render_rows"), run.frames.back().surfels,
      out.c_str());
  return cli::kOk;
}

}  // namespace

Command bench_command() {
  std::vector<cli::Option> options = {
      {"preset", "NAME", "synthetic preset: tiny, lab, large-deformation, room", "lab"},
      {"frames", "N",
       "frames to track (--ablation: 0 = the whole preset, the default there; --scaling: 8)", "30"},
      {"width", "W", "render width (scales the surfel count)", "from the preset"},
      {"height", "H", "render height", "from the preset"},
      {"segmentation", "clean|noisy",
       "segmentation of the synthetic frames (--ablation: noisy unless set)", "clean"},
      {"out", "FILE", "JSON report (--ablation: ablation.json, plus the table as .md)",
       "bench.json"},
      {"ablation", "",
       "run the paper's ablation rows (SuPer, + morph, NoSoftLabel, Semantic-SuPer without and "
       "with morph, without JSD-ICP) on every preset of --presets; --frames 0 = whole presets; "
       "--set KEY=V applies to every row",
       ""},
      {"presets", "LIST", "--ablation: comma-separated synthetic presets", "lab,large-deformation"},
      {"rows", "LIST", "--ablation: run only these rows (comma-separated; " + row_ids() + ")",
       "all"},
      {"seeds", "LIST",
       "--ablation: run every row on the scene drawn with each of these seeds (noise and "
       "segmentation errors; comma-separated) and report the mean of the runs and their range",
       "the preset's seed"},
      {"render-rows", "on|off",
       "--ablation: the two render-loss rows (Table II; about 6x slower each on lavapipe)", "on"},
      {"scaling", "",
       "track the preset at each of --sizes and fit ms per frame (all, device, host) against the "
       "surfel count (scaling.json; --frames defaults to 8)",
       ""},
      {"sizes", "LIST", "--scaling: comma-separated WIDTHxHEIGHT",
       "320x240,640x480,960x720,1280x960"}};
  for (auto& o : tracker_options()) options.push_back(o);
  for (auto& o : cli::device_options()) options.push_back(o);
  return {
      {"bench", "time the tracker on a synthetic preset (per-stage GPU and wall times as JSON)",
       "semsuper bench [--preset lab] [--frames N] [options]\n       semsuper bench --ablation "
       "[--presets lab,large-deformation] [--rows LIST] [--frames N] [--out ablation.json]\n"
       "       semsuper bench --scaling [--preset lab] [--sizes 320x240,640x480,...]\n"
       "       semsuper bench merge A.json B.json ... --out ablation.json\n"
       "       semsuper bench --segmentation-models unet,unetpp,deeplabv3plus --out DIR "
       "[--preset tiny] [--epochs N] [compare options: python3 -m "
       "semsuper.segmentation.compare --help]",
       "Renders the preset in memory, tracks it and writes medians over frames of every "
       "stage's wall-clock "
       "and GPU-timestamp time, dispatch and surfel counts, and the accuracy against the "
       "ground truth. With --ablation it runs the paper's ablation rows (Tables I-II: SuPer, "
       "SuPer + morph, NoSoftLabel, Semantic-SuPer without and with morph, without JSD-ICP) on "
       "each preset with noisy segmentation and writes the reprojection errors over all points "
       "and over points near class boundaries as JSON and as a Markdown table. --rows runs "
       "a subset, so the rows (and presets) can run as separate jobs; bench merge joins their "
       "JSON files into one report and table (docs/many-recordings.md). "
       "--segmentation-models trains each network 4-fold over synthetic trials, segments "
       "and tracks the held-out trial, and writes the paper's Table III (docs/segmentation.md).",
       options, 1000},
      run_bench};
}

}  // namespace semsuper::tools
