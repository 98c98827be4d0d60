// semsuper synth: writes a synthetic deforming surgical-like scene as a native dataset.
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "commands.h"
#include "progress.h"
#include "semsuper/synth/synth.h"

namespace semsuper::tools {

namespace {

int run_synth(const cli::Args& args) {
  const auto out = args.get("out");
  if (!out) throw cli::UsageError("--out DIR is required");
  const std::string seg = args.get_or("segmentation", "clean");
  if (seg != "clean" && seg != "noisy")
    throw cli::UsageError("--segmentation must be clean or noisy");
  synth::SynthParams p;
  try {
    p = synth::preset(args.get_or("preset", "tiny"), seg == "noisy");
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(e.what());
  }
  p.seed = static_cast<std::uint32_t>(args.get_int("seed", p.seed));
  p.frames = static_cast<std::uint32_t>(args.get_int("frames", p.frames));
  p.width = static_cast<std::uint32_t>(args.get_int("width", p.width));
  p.height = static_cast<std::uint32_t>(args.get_int("height", p.height));
  p.camera_motion = args.flag("camera-motion");
  p.tool_leaves = args.flag("tool-leaves");
  p.push_amplitude_m =
      static_cast<float>(args.get_double("push-mm", p.push_amplitude_m * 1000) / 1000);
  p.tug_amplitude_m =
      static_cast<float>(args.get_double("tug-mm", p.tug_amplitude_m * 1000) / 1000);
  p.slide_amplitude_m =
      static_cast<float>(args.get_double("slide-mm", p.slide_amplitude_m * 1000) / 1000);
  p.slide_jerk = static_cast<float>(args.get_double("slide-jerk", p.slide_jerk));
  p.depth_noise_m =
      static_cast<float>(args.get_double("depth-noise-mm", p.depth_noise_m * 1000) / 1000);
  p.stereo_baseline_m =
      static_cast<float>(args.get_double("stereo-baseline-mm", p.stereo_baseline_m * 1000) / 1000);
  if (const auto problem = p.validate(); !problem.empty()) throw cli::UsageError(problem);
  if (std::filesystem::exists(*out) && !std::filesystem::is_empty(*out) && !args.flag("force") &&
      !args.flag("overwrite"))
    throw cli::UsageError("output folder " + *out + " is not empty (use --force)");

  std::printf("semsuper synth: preset %s, %ux%u, %u frames, %s segmentation, seed %u -> %s\n",
              p.preset.c_str(), p.width, p.height, p.frames, seg.c_str(), p.seed, out->c_str());
  const auto t0 = std::chrono::steady_clock::now();
  Progress progress("synth", p.frames);
  synth::write_dataset(p, *out, [&](std::uint32_t done, std::uint32_t) { progress.update(done); });
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "wrote %u frames in %.1f s: camera.json classes.json rgb/ depth/ semantics/ "
      "ground_truth/ tracks.json synth.json%s\n",
      p.frames, s, p.camera_motion ? "" : " kinematics/");
  return cli::kOk;
}

}  // namespace

Command synth_command() {
  cli::CommandSpec spec{
      "synth",
      "write a synthetic deforming surgical scene with exact ground truth",
      "semsuper synth --out DIR [--preset tiny|lab|large-deformation|room] [options]",
      "A lower tissue sheet pushed up and down from below, a thinner upper band lying across it, "
      "a grasper that grasps and tugs the band; rendered by semsuper's own CPU renderer. Writes "
      "the native dataset layout: rgb/ (PNG), depth/ (EXR, metres, with noise growing with "
      "depth, holes and flying pixels), semantics/ (per-class probabilities, 4-channel EXR), "
      "ground_truth/ (clean depth and labels), tracks.json (about 60 surface points: 2-D, "
      "visibility, 3-D, distance to the nearest class boundary), synth.json, and without "
      "--camera-motion the grasper's kinematics: kinematics/ (tool.yaml, joints.csv, "
      "hand_eye.json as a robot reports them: the hand-eye off by 5 mm and 3 degrees, two wrist "
      "joints by 1 degree, the stage drifting 1 mm) and the truth (ground_truth/kinematics/, "
      "ground_truth/tools.json).\n\nPresets: "
      "tiny 160x120 x 20 frames (tests); lab 640x480 x 150 (like the paper's trials); "
      "large-deformation 640x480 x 100, faster and larger push and tug; room 640x480 x 60, the "
      "same scene ten times larger at 0.9-1.4 m seen with a Kinect-like camera (fx 517, "
      "noise 4 mm at 1.2 m), the band sliding along itself up to ~100 px (60 px in one frame) "
      "for motion depth cannot see.",
      {{"out", "DIR", "output folder (created; must be empty unless --overwrite)", ""},
       {"preset", "NAME", "tiny, lab, large-deformation or room", "tiny"},
       {"segmentation", "clean|noisy", "noisy: boundary jitter, misclassified blobs, flicker",
        "clean"},
       {"seed", "N", "random seed (the output is a pure function of preset, options and seed)",
        "1"},
       {"frames", "N", "number of frames", "from the preset"},
       {"width", "W", "image width", "from the preset"},
       {"height", "H", "image height", "from the preset"},
       {"push-mm", "MM", "peak push of the lower sheet", "from the preset"},
       {"tug-mm", "MM", "peak tug of the grasper", "from the preset"},
       {"slide-mm", "MM", "peak slide of the band along itself (before the room's 10x)",
        "from the preset"},
       {"slide-jerk", "F",
        "share of the slide in one frame (10 to 11); 0: smooth from frame 10 to 35", "0.6"},
       {"depth-noise-mm", "MM", "depth noise std at 10 cm (grows with depth squared)", "0.3"},
       {"camera-motion", "", "add a slow camera drift (no kinematics/ then)", ""},
       {"tool-leaves", "",
        "the grasper lets go, leaves the view (40-48 % of the frames) and returns (56-66 %)", ""},
       {"stereo-baseline-mm", "MM",
        "also render a rectified right view (right/) this far to the "
        "right, for stereo depth",
        "0 (none)"},
       {"force", "", "write into a non-empty folder", ""},
       {"overwrite", "", "the same as --force (its earlier name)", ""}},
      0};
  return {spec, run_synth};
}

}  // namespace semsuper::tools
