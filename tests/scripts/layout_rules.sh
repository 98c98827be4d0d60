#!/usr/bin/env bash
# The house rules of docs/architecture.md, checked on the sources: io/ includes neither the method
# (tracker/, its sub-libraries) nor the engine; python/ includes nothing from tools/; no source
# file in tracker/ passes 600 lines.
set -euo pipefail
cd "${SOURCE_DIR:?}"
fail=0
# Headers of the method and the engine, by their include paths.
method='semsuper/(engine|tracker|pipeline|segmentation|stereo)/|semsuper/tool/(particle_filter|tool_surface|tool_run|tool_params)\.h'
if hits=$(grep -rnE "#include \"($method)" io/ --include='*.h' --include='*.cpp'); then
  echo "io/ includes the method or the engine:"; echo "$hits"; fail=1
fi
# tools/ headers are included by their bare names ("cli.h", "tracking.h", ...).
tools_headers=$(cd tools/semsuper && ls *.h | paste -sd'|')
if hits=$(grep -rnE "#include \"($tools_headers)\"" python/src); then
  echo "python/ includes tools/:"; echo "$hits"; fail=1
fi
while read -r lines file; do
  [[ "$file" == total ]] && continue
  if (( lines > 600 )); then echo "$file: $lines lines (at most 600 in tracker/)"; fail=1; fi
done < <(find tracker -name '*.cpp' -o -name '*.h' | xargs wc -l)
# A rule that cannot fail is no rule: each check must catch a planted violation.
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
printf '#include "semsuper/tracker/tracker.h"\n' > "$tmp/x.cpp"
grep -qE "#include \"($method)" "$tmp/x.cpp" || { echo "the io/ check misses a planted include"; fail=1; }
printf '#include "tracking.h"\n' > "$tmp/y.cpp"
grep -qE "#include \"($tools_headers)\"" "$tmp/y.cpp" || { echo "the python/ check misses a planted include"; fail=1; }
(( fail == 0 )) && echo "layout rules hold"
exit "$fail"
