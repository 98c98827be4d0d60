// A run's figures on stdout, as `semsuper track` and `bench` print them: errors, near
// boundaries, accuracy, timings, the cycle.
#pragma once
#include "tracking.h"

namespace semsuper::tools {

void print_cycle(const CycleReport& cycle);
void print_run(const TrackingRun& run);

}  // namespace semsuper::tools
