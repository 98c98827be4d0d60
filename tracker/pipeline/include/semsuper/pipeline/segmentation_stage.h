// Tissue identification as a stage of a run (`track --segmentation-model`, `segment`, the ROS
// node and the Python module): a trained network labels each frame as it is read, its classes
// mapped by name onto the dataset's classes.json.
#pragma once
#include <filesystem>
#include <memory>
#include <string>

#include "semsuper/io/dataset.h"
#include "semsuper/io/frame_source.h"
#include "semsuper/segmentation/segmentation_model.h"

namespace semsuper::pipeline {

class SegmentationStage {
 public:
  /// Loads `model` and maps its classes onto `classes` (a class the table lacks: ModelError).
  SegmentationStage(const std::filesystem::path& model, segmentation::Backend backend,
                    const io::ClassTable& classes);
  /// Replaces the frame's semantics (probabilities, labels) with the network's; the time taken
  /// goes to f.stage_ms["segmentation"].
  void apply(io::Frame& f);
  const segmentation::SegmentationModel& model() const { return model_; }
  /// "unet (3 classes: ..., 320x240 input, cpu)".
  std::string description() const;

 private:
  segmentation::SegmentationModel model_;
  std::vector<std::uint32_t> to_table_;
  std::uint32_t table_size_ = 0;
};

/// Runs `stage` on every frame `source` loads.
void add_segmentation(io::FrameSource& source, std::shared_ptr<SegmentationStage> stage);

}  // namespace semsuper::pipeline
