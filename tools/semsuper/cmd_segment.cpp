// semsuper segment: label a dataset's frames with a trained network (tissue identification);
// semsuper segment train: train one (python/semsuper/segmentation, Debian's PyTorch).
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "commands.h"
#include "progress.h"
#include "segmentation_options.h"
#include "semsuper/io/dataset.h"
#include "semsuper/io/error.h"
#include "semsuper/io/image_io.h"
#include "semsuper/io/json_writer.h"
#include "tracking.h"

namespace semsuper::tools {

std::vector<cli::Option> dataset_options();
io::DatasetOptions dataset_options_from(const cli::Args& args);

namespace {

namespace fs = std::filesystem;

// `segment train ARGS` and `bench --segmentation-models`: the training is Python (PyTorch); this
// finds the package beside the executable (build tree, or the install prefix) and hands over the
// arguments.
int run_python(const std::string& module, const std::vector<std::string>& rest) {
  std::string python = SEMSUPER_PYTHON_EXECUTABLE;
  if (const char* p = std::getenv("SEMSUPER_PYTHON")) python = p;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  std::string path;
  for (const fs::path& dir : {exe.parent_path() / ".." / "python",
                              exe.parent_path() / ".." / SEMSUPER_PYTHON_INSTALL_DIR})
    if (fs::exists(dir / "semsuper" / "segmentation" / "train.py", ec))
      path = fs::weakly_canonical(dir, ec).string();
  if (const char* old = std::getenv("PYTHONPATH"); old && *old)
    path = path.empty() ? old : path + ":" + old;
  if (!path.empty()) setenv("PYTHONPATH", path.c_str(), 1);
  // The comparison tracks with this executable.
  if (!std::getenv("SEMSUPER") && !exe.empty()) setenv("SEMSUPER", exe.c_str(), 1);
  std::vector<std::string> argv = {python, "-m", module};
  argv.insert(argv.end(), rest.begin(), rest.end());
  std::vector<char*> c_argv;
  for (auto& a : argv) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  std::fflush(stdout);
  execvp(c_argv[0], c_argv.data());
  std::fprintf(stderr,
               "semsuper: cannot run %s (%s): training needs Python 3 with "
               "Debian's python3-torch, python3-torchvision and python3-onnx "
               "(scripts/install-deps.sh); SEMSUPER_PYTHON picks another interpreter\n",
               python.c_str(), std::strerror(errno));
  return cli::kFailure;
}

int run_segment(const cli::Args& args) {
  if (args.positionals().size() != 1) throw cli::UsageError("expected one dataset folder");
  const auto model = args.get("model");
  if (!model) throw cli::UsageError("--model M.onnx is required");
  const auto out = args.get("out");
  if (!out) throw cli::UsageError("--out DIR is required");
  const fs::path root = args.positionals()[0], dir = *out;
  const io::Dataset dataset = io::Dataset::open(root, dataset_options_from(args));
  segmentation::Backend backend;
  try {
    backend = segmentation::backend_from_name(args.get_or("backend", "cpu"));
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(std::string("--backend: ") + e.what());
  }
  SegmentationStage stage(*model, backend, dataset.classes());
  std::error_code ec;
  // The labels go where a dataset keeps them, so DIR/semantics can join (or be) the dataset.
  const fs::path sem = dir / "semantics", labels = dir / "labels";
  for (const fs::path& d : {sem, labels})
    if (fs::is_directory(d, ec) && !fs::is_empty(d, ec)) {
      if (!args.flag("force"))
        throw cli::UsageError(d.string() + " holds files (another segmentation, or the " +
                              "dataset's own); --force replaces them");
      for (const auto& e : fs::directory_iterator(d, ec))
        if (e.is_regular_file(ec)) fs::remove(e.path(), ec);
    }
  fs::create_directories(sem, ec);
  fs::create_directories(labels, ec);
  if (ec) throw io::IoError(dir, "cannot create the output folder: " + ec.message());
  const std::size_t frames = std::min<std::size_t>(
      dataset.frame_count(), static_cast<std::size_t>(args.get_int(
                                 "frames", static_cast<long long>(dataset.frame_count()))));
  std::printf("semsuper segment: %s, %zu frames, by %s\n", root.c_str(), frames,
              stage.description().c_str());
  Progress progress("segment", static_cast<std::uint32_t>(frames));
  io::JsonWriter j;
  j.begin_object();
  j.key("format").value("semsuper-segmentation-run").key("version").value(1);
  j.key("dataset").value(root.string()).key("model").value(fs::absolute(*model).string());
  j.key("architecture").value(stage.model().info().architecture);
  j.key("backend").value(segmentation::backend_name(backend));
  j.key("classes").begin_array();
  for (const auto& c : dataset.classes().classes) j.value(c.name);
  j.end_array();
  j.key("per_frame").begin_array();
  std::vector<double> times;
  for (std::size_t i = 0; i < frames; ++i) {
    io::Frame f = dataset.load(i);
    stage.apply(f);
    const std::string name = dataset.rgb_file(i).stem().string();  // pairs with the frame
    const std::size_t n = std::size_t{f.rgb.width} * f.rgb.height;
    io::ImageF prob{f.rgb.width, f.rgb.height, f.class_count,
                    std::vector<float>(n * f.class_count)};
    for (std::size_t p = 0; p < n; ++p)
      for (std::uint32_t c = 0; c < f.class_count; ++c)
        prob.pixels[p * f.class_count + c] = f.probabilities[c * n + p];
    io::write_image(sem / (name + ".exr"), prob);
    io::ImageF lab{f.rgb.width, f.rgb.height, 1, std::vector<float>(n)};
    for (std::size_t p = 0; p < n; ++p) lab.pixels[p] = static_cast<float>(f.labels[p]) / 255.0f;
    io::write_image(labels / (name + ".png"), lab, io::PixelType::u8);
    const double ms = f.stage_ms.at("segmentation");
    times.push_back(ms);
    j.begin_object().key("frame").value(static_cast<std::int64_t>(f.id));
    j.key("segmentation_ms").value(ms).end_object();
    progress.update(static_cast<std::uint32_t>(i + 1));
  }
  j.end_array();
  std::sort(times.begin(), times.end());
  const double median = times.empty() ? 0.0 : times[times.size() / 2];
  j.key("median_segmentation_ms").value(median);
  j.end_object();
  io::write_text_file(dir / "segmentation.json", j.str() + "\n");
  io::write_class_table(dir / "classes.json", dataset.classes());
  std::printf(
      "  outputs              %s/{semantics/<frame>.exr (probabilities), labels/<frame>.png, "
      "classes.json, segmentation.json}\n",
      dir.c_str());
  std::printf("  time per frame       %.1f ms (median)\n", median);
  return cli::kOk;
}

}  // namespace

Command segment_command() {
  auto options = dataset_options();
  options.insert(options.begin(),
                 {{"model", "M.onnx", "the network (exported by `semsuper segment train`)", ""},
                  {"out", "DIR",
                   "output folder: semantics/<frame>.exr (per-class probabilities, C channels, "
                   "the dataset layout), labels/<frame>.png (class ids), classes.json, "
                   "segmentation.json (time per frame)",
                   ""},
                  {"backend", "cpu|opencl", "where OpenCV's DNN module runs the network", "cpu"},
                  {"frames", "N", "only the first N frames", "all"},
                  {"force", "", "replace what DIR/semantics and DIR/labels hold", ""}});
  return {{"segment", "label a dataset's frames with a trained network; `segment train` trains one",
           "semsuper segment DATA --model M.onnx --out DIR [options]\n"
           "       semsuper segment train DATA... --model unet|unetpp|deeplabv3plus --out M.onnx "
           "[training options: segment train --help]",
           "Tissue identification (the paper's Section III-A): runs a U-Net, UNet++ or "
           "DeepLabV3+ exported to ONNX by `semsuper segment train` through OpenCV's DNN module "
           "and writes the per-class softmax probabilities and labels in the dataset layout. The "
           "model's classes map by name onto the dataset's classes.json. `track "
           "--segmentation-model M.onnx` does the same on the fly. docs/segmentation.md.",
           options, 1},
          run_segment};
}

int run_segment_command(const std::vector<std::string>& argv) {
  if (!argv.empty() && argv[0] == "train")
    return run_python("semsuper.segmentation.train",
                      std::vector<std::string>(argv.begin() + 1, argv.end()));
  return -1;  // not `segment train`: parsed as `segment`
}

int run_segmentation_bench(const std::vector<std::string>& argv) {
  // bench --segmentation-models LIST [compare options]: the paper's Table III comparison.
  std::vector<std::string> rest = {"--track"};
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--segmentation-models" && i + 1 < argv.size()) {
      rest.insert(rest.end(), {"--models", argv[++i]});
    } else if (a.rfind("--segmentation-models=", 0) == 0) {
      rest.push_back("--models=" + a.substr(std::strlen("--segmentation-models=")));
    } else {
      rest.push_back(a);
    }
  }
  return run_python("semsuper.segmentation.compare", rest);
}

}  // namespace semsuper::tools
