#include "semsuper/pipeline/segmentation_stage.h"

#include <chrono>
#include <stdexcept>

#include "semsuper/io/frame_source.h"

namespace semsuper::pipeline {

namespace {

std::vector<std::string> names_of(const io::ClassTable& classes) {
  std::vector<std::string> names;
  for (const auto& c : classes.classes) names.push_back(c.name);
  return names;
}

}  // namespace

SegmentationStage::SegmentationStage(const std::filesystem::path& model,
                                     segmentation::Backend backend, const io::ClassTable& classes)
    : model_(model, backend),
      to_table_(segmentation::map_classes(model, model_.info().classes, names_of(classes))),
      table_size_(static_cast<std::uint32_t>(classes.size())) {}

void SegmentationStage::apply(io::Frame& f) {
  const auto start = std::chrono::steady_clock::now();
  const auto s = segmentation::remap(model_.predict(f.rgb.pixels, f.rgb.width, f.rgb.height),
                                     to_table_, table_size_);
  f.class_count = s.class_count;
  f.probabilities = s.probabilities;
  f.labels = s.labels;
  f.stage_ms["segmentation"] =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

std::string SegmentationStage::description() const {
  const auto& i = model_.info();
  std::string classes;
  for (const auto& c : i.classes) classes += (classes.empty() ? "" : ", ") + c;
  return i.architecture + " (" + std::to_string(i.classes.size()) + " classes: " + classes + "; " +
         std::to_string(i.input_width) + "x" + std::to_string(i.input_height) + " input; " +
         segmentation::backend_name(model_.backend()) + ")";
}

void add_segmentation(io::FrameSource& source, std::shared_ptr<SegmentationStage> stage) {
  source.load = [base = source.load, stage = std::move(stage)](std::size_t i) {
    io::Frame f = base(i);
    stage->apply(f);
    return f;
  };
}

}  // namespace semsuper::pipeline
